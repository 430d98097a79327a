"""Per-region culling (cull=true): a tile's mask holds every slot its rays hit, through copies too;
the image stays the same, with far fewer primitive evaluations; edits compile nothing; the
conservative head start keeps its guarantee."""
import numpy as np
from hypothesis import HealthCheck, example, given, settings, strategies as st

from addon.core import culling, preset
from addon.core.camera import pixel_rays
from addon.core.catalog import DOMAIN, PRIMITIVE
from addon.core.flatten import flatten
from addon.core.mathutil import transform_points
from addon.core.preset import PAPER_SCENES
from addon.core.scene import Camera, Light, RenderSettings, Scene, make_node
from addon.eval.metrics import compare_frames
from addon.gpu.methods import CULL_TILE
from addon.gpu.renderer import program_compiles
from addon.gpu.settings import ground_truth, method_defaults

SIZE = (64, 40)
CAMERA = Camera(location=(0.0, -9.0, 2.0), rotation_euler=(1.35, 0.0, 0.0), lens=28.0, clip_end=80.0)
kinds = st.sampled_from(["sphere", "box", "torus", "capsule", "cylinder", "cone", "box_frame", "hex_prism"])


@st.composite
def scenes(draw):
    """A floor and a few primitives, some in unions and subtractions, some seen through copies."""
    def prim(i):
        return make_node(f"p{i}_{draw(st.integers(0, 10 ** 6))}", draw(kinds),
                         location=tuple(draw(st.floats(-3, 3)) for _ in range(2)) + (draw(st.floats(0, 2)),),
                         rotation_euler=tuple(draw(st.floats(-1, 1)) for _ in range(3)),
                         scale=(draw(st.sampled_from([0.3, 0.6, 1.0])),) * 3)
    objs = [make_node("floor", "plane")]
    for i in range(draw(st.integers(1, 4))):
        shape = draw(st.sampled_from(["prim", "union", "cut", "repeat", "mirror", "polar"]))
        a, b = prim(2 * i), prim(2 * i + 1)
        wrap = {"prim": lambda: a,
                "union": lambda: make_node(f"u{i}", "union", children=[a, b]),
                "cut": lambda: make_node(f"c{i}", "subtraction", children=[a, b]),
                "repeat": lambda: make_node(f"r{i}", "repeat", {"spacing": (2.5, 0.0, 0.0), "count": (3, 0, 0)},
                                            children=[a]),
                "mirror": lambda: make_node(f"m{i}", "mirror", {"axes": (True, False, False)},
                                            location=(0.0, 1.0, 0.0), children=[a, b]),
                "polar": lambda: make_node(f"o{i}", "polar_repeat", {"count": 5}, location=(0.0, 2.0, 0.0),
                                           children=[make_node(f"q{i}", "sphere", {"radius": 0.3},
                                                               location=(1.5, 0.0, 0.5))])}[shape]
        objs.append(wrap())
    return Scene(camera=CAMERA, objects=tuple(objs), lights=(Light(type="SUN"),),
                 render=RenderSettings(resolution=SIZE, shadows=False))


def node_fields(flat, p):
    """Each node's own field at world point p, through its ancestors' frames and folds."""
    out = {}

    def visit(fn, q):
        if fn.spec.has_space:
            local = transform_points(fn.inv_composite, q)
        else:
            local = q
        from addon.core import reference
        out[fn.index] = float(reference.evaluate_node(fn, q)[0])
        if fn.category == PRIMITIVE:
            return
        inner = fn.spec.reference(local, **fn.node.param_dict) if fn.category == DOMAIN else local
        for c in fn.live_children:
            visit(c, inner)
    for r in flat.live_roots:
        visit(r, np.atleast_2d(p))
    return out


def _mask_has(mask, bit):
    return (int(mask[bit >> 5]) >> (bit & 31)) & 1 == 1


FLOOR_AND_COPIES = Scene(camera=CAMERA, objects=(
    make_node("floor", "plane"),
    make_node("row", "repeat", {"spacing": (2.5, 0.0, 0.0), "count": (3, 0, 0)},
              children=[make_node("post", "capsule", location=(0.0, 0.0, 1.0))]),
    make_node("pair", "mirror", {"axes": (True, False, False)}, location=(0.0, 1.0, 0.0),
              children=[make_node("ball", "sphere", location=(2.0, 0.0, 0.6))])),
    lights=(Light(type="SUN"),), render=RenderSettings(resolution=SIZE, shadows=False))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(scene=scenes())
@example(scene=FLOOR_AND_COPIES)
def test_a_tiles_mask_holds_every_slot_its_rays_hit(renderer, scene):
    plain = renderer.render(scene, ground_truth(), size=SIZE)
    culled = renderer.render(scene, ground_truth().with_(cull=True), size=SIZE)
    masks = culled.low["cull_mask"]
    flat = flatten(scene)
    plan = culling.plan(flat)
    ys, xs = np.nonzero(plain.hit)
    ro, rd, _, zscale = pixel_rays(scene.camera, *SIZE, np.stack([xs + 0.5, ys + 0.5], -1))
    t = plain.depth[ys, xs] / zscale
    eps = 2e-3 * np.maximum(t, 1.0)
    checked = 0
    for k in range(len(xs)):
        fields = node_fields(flat, ro[k] + t[k] * rd[k])
        mask = masks[ys[k] // CULL_TILE, xs[k] // CULL_TILE]
        for s in plan.slots:
            if s.group_cluster < 0 and abs(fields[s.node]) < eps[k]:    # the ray hit this slot's solid
                assert _mask_has(mask, s.bit), f"pixel {(xs[k], ys[k])}: slot {s.bit} hit but culled"
                checked += 1
    assert checked > 0


def test_culling_keeps_the_paper_scenes_and_cuts_primitive_evaluations(renderer):
    for name in PAPER_SCENES:
        scene = preset.load(name)                                   # shadows on, as the presets have them
        size = (96, 54)
        for method in ("sphere", "skipping"):
            s = method_defaults(method).with_(count_primitives=True)
            plain = renderer.render(scene, s, size=size)
            culled = renderer.render(scene, s.with_(cull=True), size=size)
            m = compare_frames(plain, culled)
            # only rays that graze an edge may go either way: where their steps land decides; and
            # the far checker of Primitives aliases at this size, so a hair's difference in t flips
            # a square's colour (38 dB there, 42 to 88 dB on the others)
            assert m["missed_fraction"] <= 0.003 and m["psnr"] >= 35, (name, method, m)
            assert np.mean(plain.hit != culled.hit) <= 0.003, (name, method)
            fewer = plain.stats.primitive_evaluations.per_pixel / culled.stats.primitive_evaluations.per_pixel
            assert fewer >= 1.5, (name, method, fewer)


def test_edits_with_culling_move_the_boxes_and_compile_nothing(renderer):
    def scene(x):
        return Scene(camera=CAMERA, objects=(make_node("floor", "plane"),
                                             make_node("mover", "sphere", {"radius": 0.4}, location=(x, 0.0, 0.5)),
                                             make_node("still", "box", location=(-2.0, 0.0, 0.5))),
                     lights=(Light(type="SUN"),), render=RenderSettings(resolution=SIZE, shadows=True))
    s = ground_truth().with_(cull=True)
    first = renderer.render(scene(2.0), s, size=SIZE)
    before = program_compiles()
    moved = renderer.render(scene(-0.5), s, size=SIZE)
    assert program_compiles() == before
    assert not np.array_equal(first.low["cull_mask"], moved.low["cull_mask"])
    assert compare_frames(renderer.render(scene(-0.5), ground_truth(), size=SIZE), moved)["missed_pixels"] == 0


def test_the_conservative_head_start_keeps_its_guarantee_with_culling(renderer):
    from tests.gpu.test_skipping import head_starts_never_pass_a_surface
    for scene in (FLOOR_AND_COPIES, preset.load("sponza").with_render(shadows=False)):
        frame, hit = head_starts_never_pass_a_surface(renderer, scene, cull=True)
        assert hit.any() and frame.stats.settings.cull


def test_a_cube_scaled_to_a_plate_renders_as_the_plate_with_and_without_culling(renderer):
    """A 3 x 0.003 x 1 m plate made by scaling a unit cube is the same image as a box of that size:
    its scale goes into its size, so no halo of false hits where the field of a scaled frame (the
    distance times 0.003) fell below the hit threshold in the air beside it, and culling (which
    left that halo out in the tiles that miss the plate) gives the same image."""
    from addon.gpu.settings import ground_truth
    cam = Camera(location=(0, -6, 1.5), rotation_euler=(1.35, 0, 0))
    lights = (Light(type="SUN", rotation_euler=(0.6, 0.2, 0.3)),)
    scaled = Scene(camera=cam, lights=lights, render=RenderSettings(shadows=False), objects=(
        make_node("plate", "box", {"size": (1, 1, 1)}, location=(0, 0, 1), rotation_euler=(0.3, 0.2, 0.4),
                  scale=(3.0, 0.003, 1.0)),))
    sized = Scene(camera=cam, lights=lights, render=RenderSettings(shadows=False), objects=(
        make_node("plate", "box", {"size": (3.0, 0.003, 1.0)}, location=(0, 0, 1), rotation_euler=(0.3, 0.2, 0.4)),))
    size = (64, 36)
    ref = renderer.render(sized, ground_truth(), size=size)
    for scene in (scaled, sized):
        for cull in (False, True):
            f = renderer.render(scene, ground_truth().with_(cull=cull), size=size)
            assert int(f.hit.sum()) == int(ref.hit.sum())
            np.testing.assert_allclose(f.depth[ref.hit], ref.depth[ref.hit], rtol=1e-4)
            np.testing.assert_allclose(f.rgba, ref.rgba, atol=2e-3)
