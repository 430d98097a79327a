"""The Skipping Spheres method: conservative head starts never pass a surface, the pre-pass
off gives the sphere image, the stats add up, and the inflation rules of the paper."""
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from addon.core import reference
from addon.core.camera import pixel_rays
from addon.core.flatten import flatten
from addon.core.scene import Camera, Light, RenderSettings, Scene, make_node
from addon.gpu.settings import ground_truth, method_defaults

SIZE = (48, 32)
F = 4


def _sample_positions(w, h, spp_side):
    """Every full-resolution sample position of the frame (pixel units), with its texel."""
    ys, xs = np.mgrid[0:h, 0:w]
    offs = (np.arange(spp_side) + 0.5) / spp_side
    pts, texels = [], []
    for oy in offs:
        for ox in offs:
            pts.append(np.stack([xs.ravel() + ox, ys.ravel() + oy], -1))
            texels.append(np.stack([ys.ravel() // F, xs.ravel() // F], -1))
    return np.concatenate(pts), np.concatenate(texels)


def head_starts_never_pass_a_surface(renderer, scene, spp_side=2, **settings):
    frame = renderer.render(scene, method_defaults("skipping").with_(head_start="conservative", lowres_factor=F,
                                                                     **settings), size=SIZE)
    head = frame.low["head_start"][..., 0]
    pix, tex = _sample_positions(*SIZE, spp_side)
    ro, rd, tmin, _ = pixel_rays(scene.camera, *SIZE, pix)
    tmax = np.full(len(ro), 1e9)     # every surface on the ray, past the far clip too: stricter than the frame
    t_true = reference.trace_rays(flatten(scene), ro, rd, tmin, tmax)
    t_head = np.maximum(head[tex[:, 0], tex[:, 1]].astype(np.float64), tmin)
    hit = np.isfinite(t_true)
    bad = hit & (t_head > t_true * (1 + 2e-6) + 1e-6)
    assert not bad.any(), f"{bad.sum()} sample rays start beyond their first surface, e.g. " \
                          f"t_head {t_head[bad][:3]} vs t_true {t_true[bad][:3]}"
    return frame, hit


prim_kinds = st.sampled_from(["sphere", "box", "cylinder", "torus", "capsule", "box_frame", "cone", "octahedron"])


@st.composite
def random_scene(draw):
    rng_seed = draw(st.integers(0, 2 ** 31 - 1))
    rng = np.random.default_rng(rng_seed)
    n = draw(st.integers(1, 5))
    nodes = []
    for i in range(n):
        kind = draw(prim_kinds)
        thin = draw(st.booleans())
        far = draw(st.booleans())
        loc = rng.uniform(-2, 2, 3) * (8.0 if far else 1.0) + (0, 14.0 if far else 0.0, 0)
        scale = (rng.uniform(0.02, 0.3) if far else 1.0) * (np.array([1, 1, 0.01 if thin else 1]))
        scale = tuple(max(float(v), 0.005) for v in scale)
        nodes.append(make_node(f"n{i}", kind, location=tuple(loc), rotation_euler=tuple(rng.uniform(-1, 1, 3)),
                               scale=scale))
    if draw(st.booleans()) and n >= 2:
        nodes = [make_node("cut", "subtraction", children=nodes[:2]), *nodes[2:]]
    inside = draw(st.booleans())
    if inside:       # the camera inside a big shell
        nodes.append(make_node("shell", "sphere", {"radius": 30.0}, location=(0, 0, 0)))
    cam = Camera(location=(0.0, -6.0, 0.5), rotation_euler=(1.5, 0.0, float(rng.uniform(-0.3, 0.3))),
                 lens=float(rng.uniform(25, 80)), clip_end=100.0)
    return Scene(camera=cam, objects=tuple(nodes), render=RenderSettings(resolution=SIZE, shadows=False))


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(scene=random_scene())
def test_conservative_head_start_never_passes_the_first_surface(renderer, scene):
    head_starts_never_pass_a_surface(renderer, scene)


def test_thin_far_and_inside_cases_explicitly(renderer):
    thin = make_node("blade", "box", {"size": (2.0, 0.002, 2.0)}, location=(0, 0, 0.5), rotation_euler=(0.3, 0, 0.2))
    tiny = make_node("speck", "sphere", {"radius": 0.1}, location=(0.3, 15.0, 0.6))    # a pixel wide, 16 texels away
    hole = make_node("cut", "subtraction", children=[make_node("slab", "box", {"size": (3, 0.5, 3)}, location=(0, 3, 0)),
                                                     make_node("bore", "cylinder", {"radius": 0.3, "height": 2},
                                                               location=(0, 3, 0.5), rotation_euler=(1.5708, 0, 0))])
    shell = make_node("room", "onion", {"thickness": 0.2}, children=[make_node("ball", "sphere", {"radius": 60.0})])
    cam = Camera(location=(0.0, -5.0, 0.5), rotation_euler=(1.5708, 0.0, 0.0), lens=50.0, clip_end=200.0)
    for objs in [(thin,), (tiny,), (hole,), (thin, tiny, hole, shell)]:
        frame, hit = head_starts_never_pass_a_surface(renderer, Scene(camera=cam, objects=objs,
                                                                      render=RenderSettings(shadows=False)))
        assert hit.any()


def test_prepass_off_gives_the_sphere_image_exactly(renderer):
    from addon.core import preset
    scene = preset.load("sponza")
    gt = renderer.render(scene, ground_truth(), size=SIZE)
    off = renderer.render(scene, method_defaults("skipping").with_(prepass=False, full_trace="sphere", cull=False,
                                                                   hit_eps=ground_truth().hit_eps), size=SIZE)
    assert np.array_equal(gt.rgba, off.rgba) and np.array_equal(gt.depth, off.depth)
    assert off.stats.steps.prepass == 0
    # the pre-pass is not branched around: no pre-pass program runs at all
    assert list(off.stats.pass_ms) == ["main"] and list(gt.stats.pass_ms) == ["main"]
    on = renderer.render(scene, method_defaults("skipping"), size=SIZE)
    assert list(on.stats.pass_ms) == ["prepass", "main"]


@pytest.mark.parametrize("mode", ["paper", "conservative"])
def test_stats_count_each_pass_and_add_up(renderer, mode):
    from addon.core import preset
    scene = preset.load("columns")
    f = renderer.render(scene, method_defaults("skipping").with_(head_start=mode, shadow_prepass="on"), size=SIZE)
    s = f.stats.steps
    assert s.prepass > 0 and s.primary > 0 and s.shadow > 0
    assert s.total == s.prepass + s.primary + s.shadow
    assert s.prepass == f.stats.prepass_steps.primary + f.stats.prepass_steps.shadow
    assert f.stats.prepass_steps.shadow > 0
    assert s.primary == pytest.approx(float(f.steps.sum()))
    assert f.stats.steps_per_pixel == pytest.approx(s.total / (SIZE[0] * SIZE[1]))
    assert f.stats.settings.head_start == mode
    auto = renderer.render(scene, method_defaults("skipping").with_(head_start=mode), size=SIZE).stats
    assert auto.settings.shadow_prepass == ("off" if renderer.software else "on")   # what "auto" chose, said
    assert (auto.prepass_steps.shadow > 0) == (auto.settings.shadow_prepass == "on")


def test_supersampling_reuses_the_head_start(renderer):
    from addon.core import preset
    scene = preset.load("primitives").with_render(spp=4, shadows=False)
    f1 = renderer.render(scene.with_render(spp=1), method_defaults("skipping"), size=SIZE)
    f4 = renderer.render(scene, method_defaults("skipping"), size=SIZE)
    assert f4.stats.steps.prepass == f1.stats.steps.prepass
    head_starts_never_pass_a_surface(renderer, scene, spp_side=2)


@pytest.mark.parametrize("name", ["columns", "primitives"])
def test_accelerated_shadows_inherit_nothing_and_save_where_it_is_safe(renderer, name):
    """A full-resolution shadow ray skips only the stretch its texel's low-res ray proved clear of
    every occluder within reach of its penumbra, and traces the rest itself: the image is the one
    without the pre-pass's shadow rays (no pixel takes its texel's penumbra), and under a sun,
    whose rays mostly leave the surface clear of everything, it takes fewer evaluations."""
    from addon.core import preset
    from addon.eval.metrics import compare_frames
    scene = preset.load(name).with_render(shadows=True)
    size = (192, 108)
    fast = method_defaults("skipping").with_(shadow_prepass="on")
    on = renderer.render(scene, fast, size=size)
    off = renderer.render(scene, fast.with_(shadow_prepass="off"), size=size)
    shadow = lambda f: f.stats.steps.shadow                       # noqa: E731 (full pass)
    pre_shadow = lambda f: f.stats.prepass_steps.shadow           # noqa: E731
    assert pre_shadow(on) > 0 and pre_shadow(off) == 0
    assert shadow(on) <= shadow(off)
    if name == "primitives":
        assert shadow(on) < 0.8 * shadow(off)
    m = compare_frames(off, on)
    assert m["psnr"] > 45 and m["missed_pixels"] == 0, m

def test_a_shadow_ray_whose_texel_passed_deep_through_an_occluder_is_dark_without_evaluating(renderer):
    """Under a thick slab, each texel's shadow ray goes deeper into the slab than its pixels' rays
    are from it, so those rays pass inside the slab too: they are dark (as their own trace would
    say) and evaluate nothing. The image is the one without the pre-pass's shadow rays."""
    from addon.eval.metrics import compare_frames
    ground = make_node("ground", "plane", location=(0, 0, 0))
    slab = make_node("slab", "box", {"size": (3.0, 3.0, 2.0)}, location=(0, 0, 2.5))
    cam = Camera(location=(0.0, -9.0, 6.0), rotation_euler=(0.9, 0.0, 0.0), lens=35.0, clip_end=100.0)
    sun = Light(type="SUN", rotation_euler=(0.3, 0.0, 0.0), angle=0.05)   # no face near its terminator
    scene = Scene(camera=cam, lights=(sun,), objects=(ground, slab), render=RenderSettings(shadows=True))
    size = (192, 128)
    fast = method_defaults("skipping").with_(shadow_prepass="on")
    on = renderer.render(scene, fast, size=size)
    off = renderer.render(scene, fast.with_(shadow_prepass="off"), size=size)
    assert (on.low["shadow_start_0"][..., 3] > 0).any()           # some texels went deep into the slab
    unshadowed = renderer.render(scene.with_render(shadows=False), fast, size=size)
    lum = lambda f: f.rgba[..., :3].mean(-1)                             # noqa: E731
    umbra = off.hit & (off.shadow_steps > 0) & (lum(off) < 0.5 * lum(unshadowed))   # the sun's light is gone
    assert umbra.sum() > 100
    free = umbra & (on.shadow_steps == 0)
    assert free.sum() > 0.5 * umbra.sum(), (free.sum(), umbra.sum())
    assert on.stats.steps.shadow < off.stats.steps.shadow
    m = compare_frames(off, on)
    assert m["psnr"] > 50 and m["missed_pixels"] == 0, m
