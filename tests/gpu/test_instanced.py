"""Instanced programs on the GPU: the field of the written program, bit for bit; the cells' lists give
it exactly wherever it is below their reach and a lower bound elsewhere; listed frames show what
unlisted ones show and the conservative head start keeps its guarantee; adding, deleting, hiding,
reordering objects and crossing a repeat cell compile nothing; loops stop at the iteration budget."""
import dataclasses

import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st

from addon.core.preset import PAPER_SCENES
from addon.core.scene import Camera, Light, Material, RenderSettings, Scene, make_node
from addon.eval.metrics import compare_frames
from addon.gpu.renderer import Renderer, program_compiles
from addon.gpu.settings import ground_truth, method_defaults

WRITTEN = ground_truth().with_(layout="written")
FLAT = ground_truth().with_(layout="instanced", lists="none")
CELLS = ground_truth().with_(layout="instanced", lists="cells")
CAMERA = Camera(location=(0.0, -11.0, 5.0), rotation_euler=(1.1, 0.0, 0.0), lens=30.0, clip_end=60.0)
LIGHTS = (Light(type="SUN", rotation_euler=(0.6, 0.2, 0.5), angle=0.1),)
prims = st.sampled_from(["sphere", "box", "torus", "capsule", "cylinder", "round_box", "ellipsoid", "cone"])


@st.composite
def trees(draw, depth=2):
    """A subtree: a primitive, or an operator of every category over a few subtrees."""
    name = f"n{draw(st.integers(0, 10 ** 9))}"
    loc = tuple(draw(st.floats(-2, 2)) for _ in range(3))
    rot = tuple(draw(st.floats(-1, 1)) for _ in range(3))
    if depth == 0 or draw(st.integers(0, 2)) == 0:
        scale = draw(st.sampled_from([(1, 1, 1), (0.5, 0.5, 0.5), (1.0, 0.4, 1.3)]))
        return make_node(name, draw(prims), location=loc, rotation_euler=rot, scale=scale,
                         material=Material(color=tuple(draw(st.floats(0, 1)) for _ in range(3))))
    op = draw(st.sampled_from(["union", "smooth_union", "subtraction", "smooth_subtraction", "intersection",
                               "smooth_intersection", "repeat", "mirror", "twist", "round", "onion", "elongate"]))
    kids = draw(st.lists(trees(depth - 1), min_size=1 if op != "subtraction" else 2, max_size=4))
    params = {"smooth_union": {"k": 0.3}, "smooth_subtraction": {"k": 0.2}, "smooth_intersection": {"k": 0.2},
              "repeat": {"spacing": (2.2, 0.0, 0.0), "count": (draw(st.sampled_from([0, 3])), 0, 0)},
              "mirror": {"axes": (True, False, False)}, "twist": {"rate": 0.4}, "round": {"radius": 0.1},
              "onion": {"thickness": 0.1}, "elongate": {"size": (0.5, 0.0, 0.0)}}.get(op, {})
    return make_node(name, op, params, location=loc, rotation_euler=rot, children=kids)


def _points(n, seed=0, spread=4.0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-spread, spread, (n, 3))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(objects=st.lists(trees(), min_size=1, max_size=4))
def test_an_instanced_program_gives_the_written_programs_field(renderer, objects):
    scene = Scene(objects=tuple(objects), lights=LIGHTS)
    pts = _points(3000)
    for variant in ("map", "mapMat"):
        written = renderer.evaluate(scene, pts, variant, settings=WRITTEN)
        inst = renderer.evaluate(scene, pts, variant, settings=FLAT)
        np.testing.assert_array_equal(inst, written)


def grid_scene(n, spacing=1.0, shadows=True, seed=0):
    """`n` primitives of four kinds in a square grid under one union, on a ground plane."""
    rng = np.random.default_rng(seed)
    kinds = [("sphere", {"radius": 0.3}), ("box", {"size": (0.5, 0.5, 0.5)}),
             ("round_box", {"size": (0.5, 0.5, 0.5), "radius": 0.08}), ("torus", {"major_radius": 0.25,
                                                                                 "minor_radius": 0.08})]
    side = int(np.ceil(np.sqrt(n)))
    kids = [make_node(f"P{i}", *kinds[i % 4], location=((i % side - (side - 1) / 2) * spacing,
                                                         (i // side - (side - 1) / 2) * spacing, 0.35),
                      rotation_euler=tuple(rng.uniform(-0.5, 0.5, 3))) for i in range(n)]
    d = side * spacing * 0.9 + 3
    cam = Camera(location=(0, -d, d * 0.75), rotation_euler=(0.93, 0, 0), lens=35, clip_end=d * 4)
    return Scene(camera=cam, lights=LIGHTS, render=RenderSettings(resolution=(64, 36), shadows=shadows),
                 objects=(make_node("ground", "plane"), make_node("grid", "union", children=kids)))


def test_the_cells_give_the_field_exactly_below_their_reach_and_a_lower_bound_elsewhere(renderer):
    scene = grid_scene(150)
    side = np.sqrt(150)
    pts = _points(20000, seed=4, spread=side / 2 + 3)
    pts[:, 2] = np.random.default_rng(5).uniform(-1.0, 5.0, len(pts))
    full = renderer.evaluate(scene, pts, settings=FLAT)
    listed = renderer.evaluate(scene, pts, settings=CELLS)
    reach = renderer._instanced_cache.cells.grid.reach
    near = full < reach
    assert near.sum() > 1000 and (~near).sum() > 1000
    np.testing.assert_array_equal(listed[near], full[near])
    assert (listed <= full).all()
    assert (listed[~near] >= reach * 0.99).all()         # rays still step that far through free space


def test_listed_frames_show_what_unlisted_frames_show(renderer):
    scene = grid_scene(120)
    size = (80, 45)
    for method in ("sphere", "skipping"):
        plain = renderer.render(scene, method_defaults(method).with_(layout="instanced", lists="none"), size=size)
        for lists in ("tiles", "cells", "both"):
            f = renderer.render(scene, method_defaults(method).with_(layout="instanced", lists=lists), size=size)
            m = compare_frames(plain, f)
            # the same surfaces; where rays land within the hit threshold moves a little, which moves a
            # shadow's edge under a small sun
            assert np.mean(plain.hit != f.hit) <= 0.002 and m["missed_fraction"] <= 0.002, (method, lists, m)
            assert m["psnr"] >= 30, (method, lists, m)
            assert f.stats.layout == "instanced" and f.stats.capped_pixels == 0


def test_the_conservative_head_start_keeps_its_guarantee_with_lists(renderer):
    from tests.gpu.test_skipping import head_starts_never_pass_a_surface
    rng = np.random.default_rng(11)
    thin = [make_node(f"t{i}", ("box", "sphere", "cylinder")[i % 3], location=tuple(rng.uniform((-3, -1, 0), (3, 6, 2))),
                      rotation_euler=tuple(rng.uniform(-1, 1, 3)),
                      scale=(float(rng.uniform(0.05, 0.4)), float(rng.uniform(0.01, 0.3)), 0.02)) for i in range(40)]
    scene = Scene(camera=Camera(location=(0.0, -9.0, 2.0), rotation_euler=(1.35, 0.0, 0.0), lens=28.0),
                  objects=(make_node("floor", "plane"), make_node("g", "union", children=thin)),
                  lights=LIGHTS, render=RenderSettings(shadows=False))
    frame, hit = head_starts_never_pass_a_surface(renderer, scene, layout="instanced", lists="both")
    assert hit.any() and frame.stats.layout == "instanced" and frame.stats.lists["tiles"]["entries"] > 0


def _frame(renderer, scene, s):
    return renderer.render(scene, s, size=(48, 27))


def test_changes_of_structure_compile_nothing_and_give_a_fresh_programs_image():
    renderer, fresh = Renderer(), Renderer()
    try:
        s = method_defaults("skipping").with_(layout="instanced")
        base = grid_scene(40)
        ground, grid = base.objects
        kids = list(grid.children)

        def with_kids(k, *extra):
            return dataclasses.replace(base, objects=(ground, dataclasses.replace(grid, children=tuple(k)), *extra))
        rep_child = make_node("post", "capsule", location=(0.0, 0.0, 0.5))
        rep = make_node("row", "repeat", {"spacing": (2.0, 0.0, 0.0), "count": (4, 0, 0)}, location=(0, 8, 0),
                        children=[rep_child])
        _frame(renderer, with_kids(kids, rep), s)
        edits = {
            "add a sphere": with_kids(kids + [make_node("new", "sphere", location=(0, 0, 2))], rep),
            "delete one": with_kids(kids[1:], rep),
            "delete every torus": with_kids([k for k in kids if k.kind != "torus"], rep),
            "reorder": with_kids(kids[::-1], rep),
            "a box turned into a sphere": with_kids([dataclasses.replace(kids[1], kind="sphere",
                                                                         params=(("radius", 0.3),))] + kids[2:], rep),
            "hide the row": with_kids(kids),
            "cross a repeat cell": with_kids(kids, dataclasses.replace(rep, children=(dataclasses.replace(
                rep_child, transform=dataclasses.replace(rep_child.transform, location=(1.6, 0.0, 0.5))),))),
        }
        for what, scene in edits.items():
            before = program_compiles()
            f = _frame(renderer, scene, s)
            assert program_compiles() == before, what
            np.testing.assert_array_equal(f.rgba, _frame(fresh, scene, s).rgba, err_msg=what)
        before = program_compiles()
        _frame(renderer, with_kids(kids + [make_node("cap", "cone")], rep), s)      # a new shape: one program
        grown = program_compiles()
        assert grown > before
        _frame(renderer, with_kids(kids + [make_node("cap", "cone"), make_node("cap2", "cone", location=(1, 0, 1))],
                                   rep), s)
        assert program_compiles() == grown
    finally:
        renderer.release()
        fresh.release()


def test_loops_stop_at_the_iteration_budget_and_say_so(renderer):
    """1,600 members evaluated at every step of 16 samples a pixel pass llvmpipe's loop cap; the
    cells' lists keep each step to a few (a tile of this 8 x 5 frame holds the whole grid)."""
    scene = grid_scene(1600).with_render(spp=16)
    s = ground_truth().with_(layout="instanced", lists="none")
    capped = renderer.render(scene, s, size=(8, 5))
    assert capped.stats.capped_pixels > 0
    listed = renderer.render(scene, s.with_(lists="cells"), size=(8, 5))
    assert listed.stats.capped_pixels == 0


def _tile_lists_by_name(cache):
    """Per tile and listed range (by its shape): the names of the members listed, in order."""
    reg = cache.tiles
    names = {fn.base: fn.node.name for fn in cache._gen.layout.nodes}
    out = {}
    slots = [s.sig for _, s in cache._listed_tiles]
    t = reg.table
    for row in range(len(t)):
        tile, k = divmod(row, reg.slots)
        start, count = int(t[row, 0]), int(t[row, 1])
        out[(tile, slots[k])] = tuple(names[int(b)] for b in reg.entries[start:start + count])
    return {key: v for key, v in out.items() if v}


def test_moves_update_the_lists_they_touch_as_a_fresh_build_would(renderer):
    """Ten moves, each rewriting only the tiles and cells the moved member touches: the tiles' lists
    are a fresh build's, the cells' field is exact below their reach and a bound elsewhere."""
    from addon.studies import scaling_scenes
    fresh_renderer = Renderer()
    try:
        s = method_defaults("skipping").with_(layout="instanced")
        scene = scaling_scenes.grid(200)
        renderer.render(scene, s, size=(96, 54))
        rng = np.random.default_rng(7)
        for k in range(10):
            scene = scaling_scenes.moved(scene, "grid", dx=float(rng.uniform(-0.6, 0.6)))
            renderer.render(scene, s, size=(96, 54))
        cache = renderer._instanced_cache
        assert cache.cells.updates > 0 and cache.tiles.updates > 0
        fresh_renderer.render(scene, s, size=(96, 54))
        fresh = fresh_renderer._instanced_cache
        assert _tile_lists_by_name(cache) == _tile_lists_by_name(fresh)
        pts = _points(20000, seed=8, spread=9.0)
        pts[:, 2] = np.random.default_rng(9).uniform(-1.0, 4.0, len(pts))
        updates = cache.cells.updates
        # (the same lists setting: the probe reads the cells as they were updated, not built afresh)
        listed = renderer.evaluate(scene, pts, settings=ground_truth().with_(layout="instanced", lists="both"))
        assert renderer._instanced_cache.cells.updates == updates
        reach = renderer._instanced_cache.cells.grid.reach
        full = renderer.evaluate(scene, pts, settings=FLAT)
        near = full < reach
        np.testing.assert_array_equal(listed[near], full[near])
        assert (listed <= full).all()
    finally:
        fresh_renderer.release()


def test_auto_writes_small_scenes_and_instances_large_ones():
    from addon.core import preset
    from addon.gpu.settings import INSTANCED_FROM
    r = Renderer()
    try:
        auto = method_defaults("skipping")
        for name in PAPER_SCENES:
            assert not r.uses_instanced(preset.load(name), auto), name       # the paper's scenes stay written
        big = grid_scene(INSTANCED_FROM)
        assert r.uses_instanced(big, auto)
        # editing the same scene just under the threshold keeps its program; another scene decides afresh
        smaller = dataclasses.replace(big, objects=(big.objects[0], dataclasses.replace(
            big.objects[1], children=big.objects[1].children[:INSTANCED_FROM - 8])))
        assert r.uses_instanced(smaller, auto)
        assert not r.uses_instanced(dataclasses.replace(smaller, name="another"), auto)
    finally:
        r.release()


def test_auto_writes_a_deep_tree_whatever_its_size():
    """An instanced program nests each operator's code in its parent's: compile time grows
    exponentially with the depth (the stress case deep_tree, 145 nodes 72 levels deep, compiled for
    minutes and took gigabytes), so auto writes a scene whose operators nest deeper than
    INSTANCED_MAX_DEPTH."""
    from addon.studies import stress
    from addon.gpu.settings import INSTANCED_FROM, INSTANCED_MAX_DEPTH
    r = Renderer()
    try:
        auto = method_defaults("skipping")
        deep = stress.deep_tree(INSTANCED_MAX_DEPTH + 1)
        shallow = stress.deep_tree(INSTANCED_MAX_DEPTH)
        wide = grid_scene(INSTANCED_FROM)
        deep = dataclasses.replace(deep, objects=deep.objects + wide.objects)     # large and deep
        shallow = dataclasses.replace(shallow, objects=shallow.objects + wide.objects)
        assert not r.uses_instanced(deep, auto)
        assert r.uses_instanced(dataclasses.replace(shallow, name="shallow"), auto)
        frame = r.render(stress.deep_tree(72), auto, size=(32, 18))
        assert frame.stats.layout == "written" and frame.hit.any()
    finally:
        r.release()
