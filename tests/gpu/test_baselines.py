"""The baselines converge to the sphere-traced depth and never start a ray beyond its first surface.

Tolerance, on pixels whose rays hit a surface away from silhouettes (the first hit of every
pixel ray from a float64 trace): each method stops before the true surface and within
the hit threshold of it, as sphere tracing does (the field at its point is below
hit_eps pixel footprints, float32 slack aside); the hit masks differ from sphere tracing's
on at most 0.5 % of the pixels (rays grazing a silhouette within the hit threshold).
"""
import numpy as np
import pytest

from addon.core import reference
from addon.core.camera import pixel_rays
from addon.core.flatten import flatten
from addon.core.scene import Camera, Material, RenderSettings, Scene, make_node
from addon.studies.bench import oracle_inputs
from addon.gpu.settings import ground_truth, method_defaults

SIZE = (64, 40)


def simple_scenes():
    cam = Camera(location=(0.5, -7.0, 2.0), rotation_euler=(1.33, 0.0, 0.08), lens=35.0)
    floor = make_node("floor", "plane", material=Material(checker_size=1.0))
    yield "primitives", Scene(camera=cam, render=RenderSettings(shadows=False), objects=(
        floor, make_node("ball", "sphere", {"radius": 0.8}, location=(-1, 0, 0.8)),
        make_node("crate", "box", {"size": (1, 1.4, 1)}, location=(1.2, 0.5, 0.5), rotation_euler=(0, 0, 0.5)),
        make_node("ring", "torus", {"major_radius": 0.6, "minor_radius": 0.15}, location=(0, 2, 1.2),
                  rotation_euler=(1.2, 0, 0))))
    yield "cut", Scene(camera=cam, render=RenderSettings(shadows=False), objects=(
        floor, make_node("cut", "subtraction", location=(0, 0, 1), children=[
            make_node("block", "box", {"size": (2.5, 1.5, 2)}),
            make_node("bore", "cylinder", {"radius": 0.5, "height": 3}, rotation_euler=(1.5708, 0, 0))])))


def true_t(scene):
    ys, xs = np.mgrid[0:SIZE[1], 0:SIZE[0]]
    px = np.stack([xs.ravel() + 0.5, ys.ravel() + 0.5], -1)
    ro, rd, tmin, zs = pixel_rays(scene.camera, *SIZE, px)
    t = reference.trace_rays(flatten(scene), ro, rd, tmin, np.full(len(tmin), 1e9))
    return t.reshape(SIZE[1], SIZE[0]), zs.reshape(SIZE[1], SIZE[0])


@pytest.mark.parametrize("method", ["enhanced", "relaxed", "ipr", "oracle"])
@pytest.mark.parametrize("name,scene", list(simple_scenes()), ids=lambda v: v if isinstance(v, str) else "")
def test_converges_to_the_true_depth_and_never_beyond(renderer, method, name, scene):
    t, zs = true_t(scene)
    gt = renderer.render(scene, ground_truth(), size=SIZE)
    inputs = oracle_inputs(scene, gt) if method == "oracle" else None
    f = renderer.render(scene, method_defaults(method), size=SIZE, inputs=inputs)
    hit_true = np.isfinite(t)
    # away from silhouettes: the 3x3 neighbourhood hits the same surface depth range
    pad = np.pad(np.where(hit_true, t, np.inf), 1, constant_values=np.inf)
    neigh = np.stack([pad[dy:dy + SIZE[1], dx:dx + SIZE[0]] for dy in range(3) for dx in range(3)])
    finite = np.all(np.isfinite(neigh), axis=0)
    spread = np.ptp(np.where(finite, neigh, 0.0), axis=0)
    interior = hit_true & finite & (spread < 0.2 * np.where(hit_true, t, 1.0))
    assert interior.mean() > 0.3
    tm = f.depth / zs
    assert np.all(f.hit[interior])
    rel = (t[interior] - tm[interior]) / t[interior]
    assert rel.min() > -1e-5, "a hit beyond the surface"
    ys, xs = np.nonzero(interior)
    ro, rd, _tmin, _ = pixel_rays(scene.camera, *SIZE, np.stack([xs + 0.5, ys + 0.5], -1))
    field = np.abs(reference.evaluate(flatten(scene), ro + tm[interior][:, None] * rd))
    footprint = tm[interior] * (36.0 / 35.0 / SIZE[0])
    assert np.all(field <= method_defaults(method).hit_eps * footprint * 1.01 + 1e-5 * tm[interior])
    assert np.mean(f.hit != gt.hit) <= 0.005


def test_ipr_head_starts_never_pass_the_first_surface(renderer):
    for _name, scene in simple_scenes():
        f = renderer.render(scene, method_defaults("ipr"), size=SIZE)
        finest = f.low["ipr_level_3"][..., 0]
        ys, xs = np.mgrid[0:SIZE[1], 0:SIZE[0]]
        t, _ = true_t(scene)
        head = finest[ys // 2, xs // 2]
        hit = np.isfinite(t)
        assert np.all(head[hit] <= t[hit] * (1 + 1e-6))
        assert f.stats.steps.prepass > 0
        # where geometry is, every level's head start is at or beyond its parent's filtered one
        levels = [f.low[f"ipr_level_{i}"][..., 0] for i in range(4)]
        for coarse, fine in zip(levels, levels[1:]):
            up = np.kron(coarse, np.ones((2, 2)))[:fine.shape[0], :fine.shape[1]]
            near = up < 50.0
            assert np.mean(fine[near] >= up[near] * (1 - 1e-6) - 1e-6) > 0.9   # the 3x3 min may step back


def test_enhanced_overrelaxation_and_relaxed_slope_take_fewer_steps(renderer):
    _name, scene = next(simple_scenes())
    plain = renderer.render(scene, ground_truth(), size=SIZE).stats.steps.primary
    enhanced = renderer.render(scene, method_defaults("enhanced"), size=SIZE).stats.steps.primary
    relaxed = renderer.render(scene, method_defaults("relaxed"), size=SIZE).stats.steps.primary
    assert enhanced < plain and relaxed < plain
    # omega = 1 is plain sphere tracing with the enhanced bookkeeping
    one = renderer.render(scene, method_defaults("enhanced").with_(omega=1.0), size=SIZE).stats.steps.primary
    assert one >= enhanced


@pytest.mark.parametrize("method", ["sphere", "enhanced", "relaxed", "ipr", "skipping"])
def test_near_clip_cutting_a_surface_gives_each_ray_its_own_side(renderer, method):
    """Near the bottom of this frame the clip plane cuts the ground: some rays start below it
    (inside), their neighbours above. A ray starting at the camera must take its own side, not
    its texel's: inheriting it made ipr report the clip plane as the surface on 2.5 % of a
    grazing frame (found by `python -m addon stress`)."""
    from addon.eval import metrics
    from addon.studies.stress import grazing_plane
    scene = grazing_plane()
    size = (128, 72)
    ref = renderer.render(scene, ground_truth().with_(max_steps=8192), size=size)
    f = renderer.render(scene, method_defaults(method), size=size)
    near = (ref.depth < 0.2) & (ref.depth > 0.1)
    assert near.sum() > 50                                  # the frame has the case in it
    missed = metrics.missed_surface(ref.depth, f.depth)
    assert missed[near].sum() == 0
    assert missed.mean() <= 0.002


def test_a_head_start_inside_a_surface_restarts_from_the_camera(renderer):
    """Start validation, with the oracle fed head starts 0.5 m inside a solid (on the outside's
    side): validated, every ray restarts from the camera and finds the true surface; without
    validation the same starts report wrong surfaces (the check can fail)."""
    cam = Camera(location=(0.0, -6.0, 0.0), rotation_euler=(1.5708, 0.0, 0.0), lens=50.0)
    scene = Scene(camera=cam, render=RenderSettings(shadows=False), objects=(
        make_node("ball", "sphere", {"radius": 1.5}), make_node("core", "box", {"size": (0.4, 0.4, 0.4)})))
    gt = renderer.render(scene, ground_truth(), size=SIZE)
    inputs = oracle_inputs(scene, gt)
    t = inputs["oracle_t"][..., 0]
    inside = np.where(t < 1e29, t + 0.5, t)
    bad = {"oracle_t": np.stack([inside, np.where(t < 1e29, 1.0, 0.0)], -1).astype(np.float32)}
    settings = method_defaults("oracle").with_(oracle_margin=0.0)
    ok = renderer.render(scene, settings, size=SIZE, inputs=bad)
    # where the ball's chord is longer than 0.5 m the starts lie inside it (near its silhouette
    # they pass clean through, which no check at the start point can see)
    deep = gt.hit & (gt.depth < 5.3)
    assert deep.sum() > 200
    rel = np.abs(ok.depth[deep] - gt.depth[deep]) / gt.depth[deep]
    assert np.all(ok.hit[deep]) and rel.max() < 1e-3
    wrong = renderer.render(scene, settings.with_(validate_start=False), size=SIZE, inputs=bad)
    rel_wrong = np.abs(wrong.depth[deep] - gt.depth[deep]) / gt.depth[deep]
    assert np.mean(~wrong.hit[deep] | (rel_wrong > 1e-2)) > 0.9
