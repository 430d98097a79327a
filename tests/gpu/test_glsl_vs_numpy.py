"""Every catalog kind: the generated GLSL distance equals its numpy twin at 2000 points.

Tolerance: |glsl - numpy| <= 2e-4 * max(1, |numpy|), float32 against float64 (the
observed error is about 4e-7).
"""
import numpy as np
import pytest

from addon.core import catalog, reference
from addon.core.scene import Material, Scene, make_node

N_POINTS = 2000
TOL = 2e-4

# operator scenes: non-default parameters, operands off-centre so every branch is reached
OPERATOR_PARAMS = {
    "smooth_union": {"k": 0.4}, "smooth_subtraction": {"k": 0.3}, "smooth_intersection": {"k": 0.5},
    "repeat": {"spacing": (1.7, 0.0, 2.1), "count": (0, 0, 3)}, "mirror": {"axes": (True, False, True)},
    "polar_repeat": {"count": 5}, "elongate": {"size": (0.8, 0.0, 0.4)}, "twist": {"rate": 0.9},
    "bend": {"rate": 0.6}, "round": {"radius": 0.15}, "onion": {"thickness": 0.1},
    "flutes": {"count": 11, "depth": 0.2, "radius": 0.6},
}


def _operands():
    return [make_node("A", "box", {"size": (1.0, 0.6, 0.8)}, location=(0.4, 0.1, 0.0), rotation_euler=(0.2, 0.0, 0.4)),
            make_node("B", "sphere", {"radius": 0.45}, location=(0.7, -0.2, 0.3))]


def scene_for(kind: catalog.NodeKind) -> Scene:
    if kind.category == catalog.PRIMITIVE:
        node = make_node("N", kind.name, location=(0.1, -0.2, 0.3), rotation_euler=(0.3, 0.5, -0.2),
                         scale=(1.3, 0.8, 1.1))
    else:
        node = make_node("N", kind.name, OPERATOR_PARAMS.get(kind.name, {}), location=(0.2, 0.0, -0.1),
                         rotation_euler=(0.0, 0.3, 0.2), children=_operands())
    return Scene(objects=(node,))


@pytest.mark.parametrize("kind", [k for k in catalog.kinds() if k.has_twin], ids=lambda k: k.name)
def test_glsl_equals_numpy(renderer, kind):
    scene = scene_for(kind)
    pts = np.random.default_rng(11).uniform(-2.5, 2.5, (N_POINTS, 3))
    gl = renderer.evaluate(scene, pts).astype(np.float64)
    ref = reference.evaluate(scene, pts.astype(np.float32).astype(np.float64))
    err = np.abs(gl - ref) / np.maximum(1.0, np.abs(ref))
    assert err.max() <= TOL, f"{kind.name}: worst {err.max():.2e} at {pts[err.argmax()]}"


def test_material_variant_agrees_with_map(renderer):
    red, blue = Material(color=(1.0, 0.0, 0.0)), Material(color=(0.0, 0.0, 1.0))
    scene = Scene(objects=(make_node("U", "union", children=[
        make_node("R", "sphere", {"radius": 0.5}, location=(-1, 0, 0), material=red),
        make_node("Bl", "box", {"size": (1, 1, 1)}, location=(1, 0, 0), material=blue)]),))
    pts = np.array([[-1.0, 0.0, 0.6], [1.0, 0.0, 0.6], [-1.6, 0.0, 0.0], [1.6, 0.2, 0.0]])
    d = renderer.evaluate(scene, pts)
    dm = renderer.evaluate(scene, pts, variant="mapMat")
    assert np.allclose(dm[:, 0], d, atol=1e-6)
    assert np.allclose(dm[[0, 2], 1:], [1, 0, 0]) and np.allclose(dm[[1, 3], 1:], [0, 0, 1])


def test_prepass_variant_inflates_about_each_origin(renderer):
    scene = Scene(objects=(make_node("S", "sphere", {"radius": 0.5}, location=(1, 0, 0)),
                           make_node("B", "box", {"size": (1, 1, 1)}, location=(-1, 0, 0))))
    pts = np.random.default_rng(2).uniform(-2, 2, (N_POINTS, 3))
    inflation = {0: 1.2, 1: 0.9}
    gl = renderer.evaluate(scene, pts, variant="mapPre", inflation=inflation)
    ref = reference.evaluate(scene, pts, inflation=inflation)
    assert np.abs(gl - ref).max() < TOL
    # a sphere of radius 0.5 inflated by 1.2 has radius 0.6 about its own centre
    assert renderer.evaluate(scene, [[1.6, 0.0, 0.0]], "mapPre", {0: 1.2, 1: 1.0})[0] == pytest.approx(0.0, abs=1e-6)


def test_thousand_primitives_in_one_scene(renderer):
    spheres = tuple(make_node(f"s{i}", "sphere", {"radius": 0.05 + 0.001 * (i % 7)},
                              location=(i % 10 - 4.5, (i // 10) % 10 - 4.5, i // 100 - 4.5)) for i in range(1000))
    scene = Scene(objects=spheres)
    pts = np.random.default_rng(5).uniform(-5, 5, (N_POINTS, 3))
    assert np.abs(renderer.evaluate(scene, pts) - reference.evaluate(scene, pts)).max() < TOL


@pytest.mark.parametrize("end", ["min", "max"])
@pytest.mark.parametrize("kind", [k for k in catalog.kinds(catalog.PRIMITIVE)
                                  if k.name != "terrain" and k.has_twin], ids=lambda k: k.name)
def test_glsl_equals_numpy_at_the_ends_of_the_ranges(renderer, kind, end):
    """Parameters at their minimum (zero sizes) and maximum (scaled down to a metre): no overflow,
    no phantom surface, the same field in both languages."""
    params = {}
    for p in kind.params:
        if p.size == 0:
            continue                  # (a file: its default)
        v = p.min if end == "min" else p.max
        params[p.name] = tuple(v for _ in range(3)) if p.is_vector else v
    scale = (1e-4,) * 3 if end == "max" else (1.0,) * 3
    scene = Scene(objects=(make_node("N", kind.name, params, scale=scale),))
    pts = np.random.default_rng(3).uniform(-2, 2, (N_POINTS, 3))
    gl = renderer.evaluate(scene, pts).astype(np.float64)
    ref = reference.evaluate(scene, pts.astype(np.float32).astype(np.float64))
    assert np.isfinite(gl).all()
    err = np.abs(gl - ref) / np.maximum(1.0, np.abs(ref))
    assert err.max() <= 1e-3, f"{kind.name} at {end}: worst {err.max():.2e}"
