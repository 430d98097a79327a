"""A scene pays only for what it uses: features it does not use are compiled out, bounding
volumes cut primitive evaluations without changing the image, provable misses are not traced."""
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings, strategies as st

from addon.core import catalog, codegen, preset, reference
from addon.core.flatten import flatten
from addon.core.scene import Light, Material, RenderSettings, Scene, make_node
from addon.gpu import methods
from addon.gpu.renderer import program_compiles
from addon.gpu.settings import ground_truth, method_defaults

BALL = make_node("ball", "sphere", {"radius": 0.5}, location=(0, 0, 0.5))
FLOOR = make_node("floor", "plane")


def main_source(renderer, scene, method="sphere"):
    s = method_defaults(method)
    gen = codegen.generate(scene, bounds=s.bounds)
    main = [p for p in methods.get(method, s).passes if p.name == "main"][0]
    return renderer.program_source(main, s, gen)


def calls(src, name):
    return len(re.findall(rf"\b{name}\s*\(", src))


def test_no_shadow_loop_without_shadow_casting_lights(renderer):
    lit = Scene(objects=(BALL, FLOOR), lights=(Light(type="SUN"),))
    dark = Scene(objects=(BALL, FLOOR), lights=(Light(type="SUN", cast_shadows=False),))
    off = lit.with_render(shadows=False)
    assert calls(main_source(renderer, lit), "shadowVisibility") >= 1
    for scene in (dark, off):
        src = main_source(renderer, scene)
        assert calls(src, "shadowVisibility") == 0 and calls(src, "softShadowSkipping") == 0


def test_no_ao_fog_or_checker_code_unless_used(renderer):
    plain = Scene(objects=(BALL, FLOOR), lights=(Light(),))
    src = main_source(renderer, plain)
    assert calls(src, "ambientOcclusion") == 0 and "uFogDensity * t" not in src and "checker.w" not in src
    ao = main_source(renderer, plain.with_render(ambient_occlusion=True))
    fog = main_source(renderer, plain.with_render(fog_density=0.1))
    checkered = Scene(objects=(BALL, make_node("floor", "plane", material=Material(checker_size=1.0))),
                      lights=(Light(),))
    assert calls(ao, "ambientOcclusion") >= 1
    assert "uFogDensity * t" in fog
    assert "checker.w" in main_source(renderer, checkered)


@pytest.mark.parametrize("ltype, marker", [("SPOT", "type == SDF_LIGHT_SPOT"), ("AREA", "type == SDF_LIGHT_AREA"),
                                           ("SUN", "type == SDF_LIGHT_SUN")])
def test_each_light_type_only_when_present(renderer, ltype, marker):
    others = [t for t in ("SUN", "POINT", "SPOT", "AREA") if t != ltype]
    without = Scene(objects=(BALL,), lights=tuple(Light(type=t) for t in others))
    with_it = Scene(objects=(BALL,), lights=(Light(type=ltype),))
    assert marker not in main_source(renderer, without)
    assert marker in main_source(renderer, with_it)


def test_positional_light_code_only_with_point_spot_or_area_lights(renderer):
    marker = "4.0 * SDF_PI * s.dist * s.dist"         # the inverse-square falloff of positional lights
    assert marker not in main_source(renderer, Scene(objects=(BALL,), lights=(Light(type="SUN"),)))
    for t in ("POINT", "SPOT", "AREA"):
        assert marker in main_source(renderer, Scene(objects=(BALL,), lights=(Light(type=t),)))


def test_toggling_a_feature_costs_one_compile_and_back_hits_the_cache(renderer):
    scene = Scene(objects=(BALL, FLOOR), lights=(Light(),), render=RenderSettings(resolution=(16, 12)))
    renderer.render(scene, ground_truth())
    before = program_compiles()
    renderer.render(scene.with_render(ambient_occlusion=True), ground_truth())
    assert program_compiles() == before + 1
    renderer.render(scene, ground_truth())
    renderer.render(scene.with_render(ambient_occlusion=True), ground_truth())
    assert program_compiles() == before + 1


# ---- bounds -------------------------------------------------------------------------------------

# kinds whose field can lie further below the true distance than their bound's box does: step
# factors (twist, bend, flutes), the ellipsoid's estimate, and intersections (max of the operands'
# distances, while their bound is the overlap of the operands' boxes)
UNDERESTIMATING = {"ellipsoid", "twist", "bend", "flutes", "intersection", "smooth_intersection"}
# every bounded primitive (plane and terrain are unbounded: see the test below)
safe_kinds = st.sampled_from([k.name for k in catalog.kinds("primitive") if k.name not in ("plane", "terrain")])


@st.composite
def bounded_tree(draw, depth=0):
    if depth >= 3 or draw(st.integers(0, 2)) == 0:
        kind = draw(safe_kinds)
        return make_node(f"n{draw(st.integers(0, 10**9))}", kind,
                         location=tuple(draw(st.floats(-3, 3)) for _ in range(3)),
                         rotation_euler=tuple(draw(st.floats(-3, 3)) for _ in range(3)),
                         scale=(draw(st.sampled_from([0.3, 1.0, 2.0])),) * 3)
    op = draw(st.sampled_from(["union", "union", "subtraction", "intersection", "smooth_union",
                               "smooth_subtraction", "smooth_intersection", "round", "onion", "repeat", "mirror",
                               "polar_repeat", "elongate", "twist", "bend", "flutes"]))
    k = draw(st.floats(0.0, 0.6))
    params = {"smooth_union": {"k": k}, "smooth_subtraction": {"k": k}, "smooth_intersection": {"k": k},
              "round": {"radius": 0.1}, "onion": {"thickness": 0.1},
              "repeat": {"spacing": (6.0, 0.0, 0.0), "count": (3, 0, 0)},
              "mirror": {"axes": (True, False, False)}, "polar_repeat": {"count": draw(st.integers(2, 8))},
              "elongate": {"size": (0.6, 0.0, 0.3)}, "twist": {"rate": draw(st.floats(-1.5, 1.5))},
              "bend": {"rate": draw(st.floats(-0.6, 0.6))}}.get(op, {})
    kids = [draw(bounded_tree(depth + 1)) for _ in range(draw(st.integers(1, 4)))]
    return make_node(f"o{draw(st.integers(0, 10**9))}", op, params,
                     location=tuple(draw(st.floats(-1, 1)) for _ in range(3)), children=kids)


# The example a fresh clone drew (random profile, seed 8): a twist around an ellipsoid and a bent
# sphere. Bounds in map() skip the ellipsoid's union where its box is farther than the sphere, and
# the box distance that stands in for it is larger than the ellipsoid's own (underestimating)
# field: the field near the surface changed, though the solid did not.
FRESH_CLONE_FAILURE = make_node("o0", "twist", {"rate": 1.0}, location=(0.0, 1.0, 0.0), children=[
    make_node("o1", "union", children=[
        make_node("o2", "bend", {"rate": 0.0}, location=(0.0, 1.0, 0.0), children=[
            make_node("n0", "sphere", {"radius": 0.5}, location=(0.0, -1.0, 0.0), scale=(0.3, 0.3, 0.3))])]),
    make_node("o3", "union", children=[
        make_node("n1", "ellipsoid", {"size": (1.0, 0.6, 0.4)}, scale=(0.3, 0.3, 0.3))])])


@settings(max_examples=60, deadline=None)
@given(tree=bounded_tree())
@example(tree=FRESH_CLONE_FAILURE)
def test_bounds_contain_their_subtree_and_keep_the_field(tree):
    scene = Scene(objects=(tree,))
    flat = flatten(scene)
    rng = np.random.default_rng(0)
    pts = rng.uniform(-12, 12, (4000, 3))
    for fn in flat.nodes:
        if fn.bound is None or fn.is_empty:
            continue
        # the subtree's solid (field <= 0) lies inside its bound, in the frame its parent sees
        frame = np.eye(4)
        for anc in _framed_chain(flat, fn):
            frame = frame @ anc.world
        local = pts @ np.linalg.inv(frame)[:3, :3].T + np.linalg.inv(frame)[:3, 3] if fn.index else pts
        inside = reference.evaluate_node(fn, local, None, False) <= 0
        assert np.all(reference.box_distance(local[inside], fn.bound) <= 1e-6)
    with_b = reference.evaluate(flat, pts, bounds=True)
    without = reference.evaluate(flat, pts, bounds=False)
    # bounds in map() never change the solid: a subtree is skipped only where its box is farther
    # than what was already found, so where that is inside a solid the result stays inside, and
    # elsewhere the point is outside the skipped subtree's box and so outside its solid
    assert np.array_equal(with_b <= 0, without <= 0), "bounds never change the solid"
    # a skipped subtree's bound distance is at most its true distance, so where the subtree's own
    # field is no smaller than its box distance the field with bounds is never larger and near the
    # surfaces unchanged; with an UNDERESTIMATING kind in the tree (the example above) its field
    # can lie below its box distance, and the stand-in raises the field, though never above the
    # true distance
    if not any(fn.spec.name in UNDERESTIMATING for fn in flat.nodes):
        assert np.all(with_b <= without + 1e-9), "bounds never make the field larger"
        near = np.abs(without) < 0.25
        assert np.allclose(with_b[near], without[near]), "and near the surfaces they change nothing"


def _framed_chain(flat, fn):
    """The framed ancestors whose frame fn's bound is expressed in (outermost first)."""
    parents = {c.index: p for p in flat.nodes for c in p.children}
    chain, node = [], parents.get(fn.index)
    while node is not None and not node.spec.has_space:
        node = parents.get(node.index)
    while node is not None:
        if node.spec.has_space:
            chain.append(node)
            break
        node = parents.get(node.index)
    return chain[::-1] if chain else []


@pytest.mark.parametrize("name", ["sponza", "columns"])
def test_bounds_cut_primitive_evaluations_keep_the_image(renderer, name):
    scene = preset.load(name)
    size = (64, 36)
    on = renderer.render(scene, method_defaults("skipping").with_(count_primitives=True, bounds=True), size=size)
    off = renderer.render(scene, method_defaults("skipping").with_(count_primitives=True, bounds=False), size=size)
    from addon.eval.metrics import display, psnr
    assert psnr(display(off.rgba), display(on.rgba)) >= 60
    assert off.stats["primitive_evaluations"]["per_pixel"] >= 2 * on.stats["primitive_evaluations"]["per_pixel"]
    assert on.stats["steps"]["total"] == pytest.approx(off.stats["steps"]["total"], rel=0.02)


def test_sky_pixels_the_prepass_proves_empty_cost_nothing(renderer):
    scene = preset.load("primitives").with_render(shadows=False)
    size = (96, 54)
    f = renderer.render(scene, method_defaults("skipping"), size=size)
    gt = renderer.render(scene, ground_truth(), size=size)
    untraced = f.steps == 0
    assert f.stats["untraced_fraction"] > 0.1            # the sky above the horizon
    assert not np.any(gt.hit[untraced]), "an untraced pixel must be one that shows nothing"
    assert f.stats["untraced_samples"] == int(untraced.sum())
    paper = renderer.render(scene, method_defaults("skipping").with_(head_start="paper"), size=size)
    assert paper.stats["untraced_fraction"] == 0.0       # the paper's head start proves nothing


def test_unbounded_subtrees_say_so():
    """Planes, terrains and endless repetition have no bound, and neither has any union holding one;
    limited repetition and everything finite has one."""
    ball = make_node("ball", "sphere", {"radius": 1.0})
    cases = {
        "plane": (make_node("p", "plane"), False),
        "terrain": (make_node("t", "terrain"), False),
        "endless repeat": (make_node("r", "repeat", {"spacing": (3.0, 3.0, 0.0), "count": (0, 0, 0)},
                                     children=[ball]), False),
        "union with a plane": (make_node("u", "union", children=[ball, make_node("p2", "plane")]), False),
        "limited repeat": (make_node("l", "repeat", {"spacing": (3.0, 0.0, 0.0), "count": (4, 0, 0)},
                                     children=[ball]), True),
        "a plane cut to a box": (make_node("i", "intersection", children=[
            make_node("p3", "plane"), make_node("b", "box", {"size": (2, 2, 2)})]), True),
    }
    for name, (node, bounded) in cases.items():
        flat = flatten(Scene(objects=(node,)))
        root = next(fn for fn in flat.nodes if fn.node.name == node.name)
        assert (root.bound is not None) == bounded, name
    assert flatten(Scene(objects=(make_node("p", "plane"), ball))).bound is None


def test_a_rounded_thin_ellipsoid_renders_the_same_twisted_by_nothing_and_with_bounds(renderer):
    """round(0.3) of a 2 x 0.2 x 0.2 ellipsoid (its field is as little as a fifth of the distance):
    under a twist of negligible rate the warp's clamp once cut a fifth of it away, and with bounds
    on a sphere beside it hid part of it. Both must show the same object as the plain one."""
    from addon.core.scene import Camera
    from addon.eval.metrics import compare_frames
    ell = make_node("e", "ellipsoid", {"size": (2.0, 0.2, 0.2)})
    rounded = make_node("r", "round", {"radius": 0.3}, children=[ell], location=(0, 0, 1))
    twisted = make_node("t", "twist", {"rate": 1e-4}, location=(0, 0, 1),
                        children=[make_node("r", "round", {"radius": 0.3}, children=[ell])])
    ball = make_node("b", "sphere", {"radius": 0.3}, location=(1.6, 0.2, 1.4))
    cam = Camera(location=(0, -5, 1.2), rotation_euler=(1.53, 0, 0), lens=40)
    size = (96, 54)

    def render(obj, bounds=False):
        scene = Scene(objects=(obj, ball, FLOOR), lights=(Light(type="SUN"),), camera=cam)
        return renderer.render(scene, ground_truth().with_(bounds=bounds), size=size)
    plain = render(rounded)
    assert plain.hit.mean() > 0.3
    for other in (render(twisted), render(rounded, bounds=True), render(twisted, bounds=True)):
        m = compare_frames(plain, other)
        assert m["missed_pixels"] == 0 and m["psnr"] >= 40, m
        assert np.array_equal(plain.hit, other.hit)


def test_loops_of_several_kinds_under_one_parent_compile_and_match_the_reference(renderer):
    """Two or more same-kind runs under one union (here 1,200 spheres, boxes and tori, and a plain
    run of 20 of each) each get their own loop counters: they compile, and the field is the
    reference evaluator's."""
    import dataclasses

    from addon.core import codegen
    from addon.core.scene import make_node
    from addon.eval.latency import grid_scene
    big = grid_scene(1200)
    kinds = [("sphere", {"radius": 0.2}), ("box", {}), ("torus", {})]
    small_kids = [make_node(f"S{i}", kinds[i % 3][0], kinds[i % 3][1], location=(i * 0.3 - 9, 1.0, 0.3))
                  for i in range(60)]
    small = dataclasses.replace(big, objects=(make_node("Row", "union", {}, children=small_kids),))
    import numpy as np

    from addon.core import reference
    for scene in (big, small):
        gen = codegen.generate(scene)
        assert len(gen.flat.groups) == 3
        pts = np.random.default_rng(3).uniform((-10, -3, -1), (10, 18, 2), (2000, 3))
        gl = renderer.evaluate(scene, pts).astype(np.float64)
        ref = reference.evaluate(scene, pts.astype(np.float32).astype(np.float64))
        assert np.abs(gl - ref).max() <= 2e-4 * max(1.0, np.abs(ref).max())
        frame = renderer.render(scene.with_render(shadows=False), size=(48, 27))
        assert frame.stats["nan_pixels"] == 0 and frame.stats["steps_per_pixel"] > 1
