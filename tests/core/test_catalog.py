"""The catalog: complete entries, and numpy twins that behave as their labels say."""
import re
from pathlib import Path

import numpy as np
import pytest

from addon.core import catalog
from addon.core.errors import PresetError

SHADERS = Path(__file__).resolve().parents[2] / "shaders"


def _distance(kind, params, point, children=()):
    from addon.core import reference
    from addon.core.scene import Scene, make_node
    scene = Scene(objects=(make_node("n", kind, params, children=list(children)),))
    return float(reference.evaluate(scene, np.array([point], dtype=np.float64))[0])


# The contract's kinds with its parameter names and meanings (sizes are full extents, Z is up): the
# distance at a point, worked out by hand from that meaning.
CONTRACT_PRIMITIVES = [
    ("sphere", {"radius": 1.0}, (0, 0, 3), 2.0),
    ("box", {"size": (2, 4, 6)}, (0, 0, 5), 2.0),                       # half of 6 below 5
    ("round_box", {"size": (2, 2, 2), "radius": 0.25}, (0, 0, 3), 2.0),
    ("torus", {"major_radius": 2.0, "minor_radius": 0.5}, (2, 0, 0), -0.5),   # in the local XY plane
    ("torus", {"major_radius": 2.0, "minor_radius": 0.5}, (0, 0, 2), 8 ** 0.5 - 0.5),
    ("capsule", {"radius": 0.5, "height": 2.0}, (0, 0, 3), 2.0),        # height along local Z
    ("cylinder", {"radius": 0.5, "height": 2.0}, (2, 0, 0), 1.5),
    ("cylinder", {"radius": 0.5, "height": 2.0}, (0, 0, 3), 2.0),
    ("cone", {"radius": 1.0, "height": 2.0}, (0, 0, -3), 2.0),
    ("plane", {}, (0, 0, 2), 2.0),
    ("plane", {}, (0, 0, -1), -1.0),                                     # solid below
]


@pytest.mark.parametrize("kind, params, point, distance", CONTRACT_PRIMITIVES)
def test_the_contracts_primitives_mean_what_it_says(kind, params, point, distance):
    assert _distance(kind, params, point) == pytest.approx(distance, abs=1e-6)


def test_the_contracts_operators_combine_their_operands_in_order():
    from addon.core.scene import make_node
    a = make_node("a", "sphere", {"radius": 1.0})
    b = make_node("b", "sphere", {"radius": 1.0}, location=(1.5, 0, 0))
    between, in_a_only = (0.75, 0, 0), (-0.5, 0, 0)
    assert _distance("union", {}, in_a_only, [a, b]) == pytest.approx(-0.5)
    assert _distance("subtraction", {}, between, [a, b]) > 0              # the first minus the others
    assert _distance("subtraction", {}, in_a_only, [a, b]) < 0
    assert _distance("subtraction", {}, in_a_only, [b, a]) > 0
    assert _distance("intersection", {}, between, [a, b]) < 0 < _distance("intersection", {}, in_a_only, [a, b])
    gap = (0.75, 0.9, 0)                                                  # outside both, near the seam
    for smooth, hard in (("smooth_union", "union"), ("smooth_intersection", "intersection"),
                         ("smooth_subtraction", "subtraction")):
        sharp = _distance(hard, {}, gap, [a, b])
        assert _distance(smooth, {"k": 1e-6}, gap, [a, b]) == pytest.approx(sharp, abs=1e-5)
        assert _distance(smooth, {"k": 0.5}, gap, [a, b]) != pytest.approx(sharp, abs=1e-3)   # k blends
    ball = make_node("ball", "sphere", {"radius": 1.0})
    two = {"spacing": (3.0, 0.0, 0.0), "count": (2, 0, 0)}                # copies at x = -1.5 and 1.5
    assert _distance("repeat", two, (1.5, 0, 0), [ball]) == pytest.approx(-1.0)
    assert _distance("repeat", two, (4.5, 0, 0), [ball]) == pytest.approx(2.0)
    endless = {"spacing": (3.0, 0.0, 0.0), "count": (0, 0, 0)}           # 0 count: endless
    assert _distance("repeat", endless, (30.0, 0, 0), [ball]) == pytest.approx(-1.0)


@pytest.mark.parametrize("kind", catalog.kinds(), ids=lambda k: k.name)
def test_entry_is_complete(kind):
    assert kind.label and kind.description
    assert callable(kind.reference)
    fn = re.match(r"(\w+)\(", kind.glsl).group(1)
    if kind.lib.startswith("generated/"):         # (a custom kind's: written for the scene's functions)
        from addon.core import customglsl
        lib = customglsl.virtual_files([customglsl.function_of(kind.param("file").default)])[kind.lib]
    else:
        lib = (SHADERS / kind.lib).read_text()
    assert re.search(rf"\b(float|vec3)\s+{fn}\s*\(", lib), f"{fn} not defined in shaders/{kind.lib}"
    assert isinstance(kind.exact, bool)
    if not kind.exact:
        assert kind.weakness, "a bound says where it is weak"
    for p in kind.params:
        # (a sampled kind's file, grid name, resolution and shell choose its grid, whose derived values
        # the GLSL reads; a custom kind's file is its code, its Lipschitz bound and box are read in
        # Python: not packed)
        assert p.name in kind.glsl or kind.category == catalog.COMBINE and p.name == "k" or \
            (kind.grid is not None or kind.custom is not None) and (p.size == 0 or not p.packed)
        assert p.packed or (kind.grid is not None or kind.custom is not None) and p not in kind.packed_params
    for p in kind.derived:
        assert p.name in kind.glsl
        assert p.validate(p.default, "default") == (tuple(p.default) if p.is_vector else p.default)
    if kind.category == catalog.PRIMITIVE:
        assert kind.aabb is not None
    else:
        assert kind.bound_op is not None


def test_parameter_validation_messages():
    sphere = catalog.get("sphere")
    with pytest.raises(PresetError, match="radius.*below its minimum"):
        sphere.validate_params({"radius": -1}, "node 'x'")
    with pytest.raises(PresetError, match="finite"):
        sphere.validate_params({"radius": float("nan")}, "node 'x'")
    with pytest.raises(PresetError, match="unknown parameter 'radus'"):
        sphere.validate_params({"radus": 1}, "node 'x'")
    with pytest.raises(PresetError, match="list of 3"):
        catalog.get("box").validate_params({"size": [1, 2]}, "node 'x'")
    with pytest.raises(PresetError, match="whole number"):
        catalog.get("polar_repeat").validate_params({"count": 2.5}, "node 'x'")
    with pytest.raises(PresetError, match="unknown kind 'blob'"):
        catalog.get("blob")


def _gradient(kind, params, p, h=1e-5):
    e = np.eye(3) * h
    return np.stack([(kind.reference(p + e[i], **params) - kind.reference(p - e[i], **params)) / (2 * h)
                     for i in range(3)], axis=-1)


@pytest.mark.parametrize("kind", catalog.kinds(catalog.PRIMITIVE), ids=lambda k: k.name)
def test_primitive_fields_are_lipschitz_and_exact_ones_have_unit_gradient(kind):
    """Exact kinds: |grad f| = 1 almost everywhere; every kind but the flagged ones: Lipschitz <= 1."""
    rng = np.random.default_rng(7)
    params = kind.defaults()
    p = rng.uniform(-2, 2, (20000, 3))
    d = rng.normal(size=p.shape)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    h = 1e-4
    slope = np.abs(kind.reference(p + h * d, **params) - kind.reference(p, **params)) / h
    g = np.linalg.norm(_gradient(kind, params, p), axis=1)
    if kind.exact:
        assert slope.max() <= 1.0 + 1e-3
        assert np.percentile(np.abs(g - 1.0), 98) < 1e-3
    elif kind.name == "ellipsoid":
        assert np.median(g) <= 1.0                  # steep only near a thin rim (see its weakness)
    else:
        assert slope.max() * kind.step_factor(params) <= 1.0 + 1e-3


def test_value_noise_slope_bound_holds():
    from addon.core.kinds.procedural import VALUE_NOISE_MAX_SLOPE, value_noise
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-50, 50, 400000), rng.uniform(-50, 50, 400000)
    h = 1e-5
    gx = (value_noise(x + h, y, 3) - value_noise(x - h, y, 3)) / (2 * h)
    gy = (value_noise(x, y + h, 3) - value_noise(x, y - h, 3)) / (2 * h)
    slope = np.hypot(gx, gy)
    assert slope.max() <= VALUE_NOISE_MAX_SLOPE
    assert slope.max() > 0.5 * VALUE_NOISE_MAX_SLOPE      # and the bound is not loose by much


def test_noise_hash_is_stable():
    """The hash is part of the file format in effect: presets must look the same tomorrow."""
    from addon.core.kinds.procedural import hash2, lattice_value
    assert hash2(np.array([0, 1, -1]), np.array([0, 2, -3]), 7).tolist() == [852157190, 1415999765, 2375461425]
    v = lattice_value(np.arange(-500, 500), np.arange(1000, 0, -1), 11)
    assert -1.0 <= v.min() < -0.99 and 0.99 < v.max() < 1.0


@pytest.mark.parametrize("name, params", [("twist", {"rate": 1.3}), ("bend", {"rate": 0.8}),
                                          ("flutes", {"count": 12, "depth": 0.1, "radius": 0.5})])
def test_warps_and_flutes_are_lipschitz_where_they_hold_and_bounds_elsewhere(name, params):
    """Inside a warp's cylinder the field (with its step factor) is Lipschitz 1; outside it is
    the distance to that cylinder plus the margin, below the distance to the operands' bound."""
    from addon.core import reference
    from addon.core.flatten import flatten
    from addon.core.scene import Scene, make_node
    scene = Scene(objects=(make_node("W", name, params, children=[
        make_node("C", "cylinder", {"radius": 0.5, "height": 2.0}),
        make_node("B", "box", {"size": (1.5, 0.3, 0.3)}, location=(0.4, 0, 0.5))]),))
    flat = flatten(scene)
    warp = flat.nodes[0]
    rng = np.random.default_rng(2)
    p = rng.uniform(-3.0, 3.0, (60000, 3))
    d = rng.normal(size=p.shape)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    q = p + 1e-4 * d
    f, fq = reference.evaluate(flat, p), reference.evaluate(flat, q)
    if warp.warp_values is None:
        inside = np.ones(len(p), bool)
    else:
        r, lo, hi, margin = warp.warp_values
        ax = list(warp.spec.warp_axes)

        def within(x):
            x = x[:, ax]
            return (np.hypot(x[:, 0], x[:, 1]) < r) & (x[:, 2] > lo) & (x[:, 2] < hi)
        inside = within(p) & within(q)
        # the operands lie in the cylinder without its margin: outside, stay below the distance to it
        x = p[:, ax]
        w0 = np.hypot(x[:, 0], x[:, 1]) - (r - margin)
        w1 = np.abs(x[:, 2] - 0.5 * (lo + hi)) - (0.5 * (hi - lo) - margin)
        to_content = np.minimum(np.maximum(w0, w1), 0) + np.hypot(np.maximum(w0, 0), np.maximum(w1, 0))
        far = ~within(p)
        assert far.sum() > 1000
        assert np.all(f[far] <= to_content[far] + 1e-9)
    slope = np.abs(fq - f) / 1e-4
    assert inside.sum() > 2000
    assert slope[inside].max() <= 1.0 + 1e-3


def test_every_primitive_bound_holds_its_solid_for_random_parameters():
    """Each bounded primitive's box holds every point where its field is <= 0, for its defaults
    and 30 random parameter sets (found: the cut sphere kept its cap above the cut, outside its
    box; a round cone with one radius larger than the other by the height reached past its box)."""
    import numpy as np
    from addon.core import reference
    from addon.core.flatten import flatten
    from addon.core.scene import Scene, make_node
    rng = np.random.default_rng(7)
    pts = rng.uniform(-4, 4, (60000, 3))

    def draw(p):
        lo, hi = max(p.min if p.min is not None else 0.0, -3.0), min(p.max if p.max is not None else 3.0, 3.0)
        if p.type == "float":
            return float(rng.uniform(lo, hi))
        if p.type == "vec3":
            return tuple(float(x) for x in rng.uniform(max(lo, 0.0), hi, 3))
        if p.type == "int":
            low = int(max(lo, 0))
            return int(rng.integers(low, max(low, int(min(hi, 8))) + 1))
        return p.default
    checked = 0
    for kind in catalog.kinds("primitive"):
        if kind.aabb is None or kind.aabb(kind.validate_params({}, kind.name)) is None:
            continue
        for trial in range(31):
            params = {} if trial == 0 else {p.name: draw(p) for p in kind.params}
            fn = flatten(Scene(objects=(make_node("n", kind.name, params),))).nodes[0]
            inside = reference.evaluate_node(fn, pts, None, False) <= 0
            assert np.all(reference.box_distance(pts[inside], fn.bound) <= 1e-6), (kind.name, params)
            checked += 1
    assert checked > 20 * 31


def test_non_uniform_scale_keeps_the_field_a_bound():
    """A unit box scaled (3, 0.5, 1) and rotated: its field is never further from zero than the
    exact distance to the scaled box (a box of size 3 x 0.5 x 1, computed directly), has its
    sign, and stays within the ratio of the scale's extremes of it."""
    import numpy as np
    from addon.core import reference
    from addon.core.flatten import flatten
    from addon.core.kinds.primitives import sd_box
    from addon.core.mathutil import euler_xyz_matrix
    from addon.core.scene import Scene, make_node
    rot = (0.3, -0.7, 1.1)
    scaled = make_node("s", "box", {"size": (1.0, 1.0, 1.0)}, rotation_euler=rot, scale=(3.0, 0.5, 1.0))
    flat = flatten(Scene(objects=(scaled,)))
    pts = np.random.default_rng(3).uniform(-5, 5, (20000, 3))
    field = reference.evaluate(flat, pts)
    local = pts @ euler_xyz_matrix(*rot)                 # world -> the box's rotated frame
    exact = sd_box(local, np.array([1.5, 0.25, 0.5]))
    # a bound on both sides of the surface: |field| <= |distance| (float32 data: 1e-5 relative)
    assert np.all(np.abs(field) <= np.abs(exact) * (1 + 1e-5) + 1e-6)
    assert np.all(np.abs(field) >= np.abs(exact) * (0.5 / 3.0) - 1e-6)
    assert np.all(np.sign(field) == np.sign(exact))
