"""A primitive scaled along its axes (Blender's S Y 0.01 on a cube) is traced as the shape it is:
the scale goes into its parameters (catalog's absorb_scale), its frame stays rigid, and its field is
the exact distance instead of the distance times the smallest factor."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from addon.core import catalog, codegen, flatten, reference
from addon.core.errors import PresetError
from addon.core.incremental import SceneCache
from addon.core.mathutil import trs_matrix
from addon.core.scene import Camera, Material, Scene, make_node
from addon.core.kinds.primitives import sd_box

ROT = (0.3, 0.2, 0.4)


def _scene(*objects):
    return Scene(camera=Camera(location=(0, -6, 1.5), rotation_euler=(1.35, 0, 0)), objects=tuple(objects))


def _local(points, m):
    inv = np.linalg.inv(m)
    return (points @ inv[:3, :3].T) + inv[:3, 3]


def test_a_cube_scaled_to_a_plate_has_the_exact_distance():
    plate = make_node("plate", "box", {"size": (1, 1, 1)}, location=(0, 0, 1), rotation_euler=ROT,
                      scale=(3.0, 0.003, 1.0))
    flat = flatten.flatten(_scene(plate))
    fn = flat.nodes[0]
    assert fn.absorbed_scale is not None and fn.param_values["size"] == pytest.approx((3.0, 0.003, 1.0))
    assert fn.scale_range == pytest.approx((1.0, 1.0)) and fn.dist_factor == pytest.approx(1.0)
    # the field is the distance to the 3 x 0.003 x 1 box in its rotated frame
    rigid = trs_matrix((0, 0, 1), ROT, (1, 1, 1))
    pts = np.random.default_rng(1).uniform(-3, 3, size=(4000, 3)) + (0, 0, 1)
    exact = sd_box(_local(pts, rigid), 0.5 * np.array([3.0, 0.003, 1.0]))
    np.testing.assert_allclose(reference.evaluate(flat, pts), exact, rtol=1e-6, atol=1e-9)
    # and the bound is the same box's
    corners = np.array([[x, y, z] for x in (-1.5, 1.5) for y in (-0.0015, 0.0015) for z in (-0.5, 0.5)])
    world = corners @ rigid[:3, :3].T + rigid[:3, 3]
    np.testing.assert_allclose(fn.bound[0], world.min(axis=0), atol=1e-9)
    np.testing.assert_allclose(fn.bound[1], world.max(axis=0), atol=1e-9)


@pytest.mark.parametrize("kind, params, scale, absorbed", [
    ("box", {"size": (1, 2, 1)}, (0.5, 4.0, 2.0), True),
    ("ellipsoid", {"size": (1, 0.6, 0.4)}, (2.0, 1.0, 0.1), True),
    ("cylinder", {"radius": 0.5, "height": 1.0}, (2.0, 2.0, 0.2), True),
    ("cone", {"radius": 0.5, "height": 1.0}, (0.7, 0.7, 3.0), True),
    ("cylinder", {"radius": 0.5, "height": 1.0}, (2.0, 1.0, 1.0), False),      # an elliptic cylinder
    ("sphere", {"radius": 0.5}, (2.0, 1.0, 1.0), True),                       # becomes an ellipsoid
    ("plane", {}, (0.001, 1.0, 1000.0), True),                                # the same plane
    ("box", {"size": (1, 1, 1)}, (1.0, 1.0, 1e-8), True),                     # any scale above degenerate
    ("round_box", {"size": (1, 1, 1), "radius": 0.1}, (2.0, 1.0, 1.0), False),  # its rounding would stretch
])
def test_which_kinds_take_their_scale(kind, params, scale, absorbed):
    node = make_node("n", kind, params, location=(0.2, 0.1, 1.0), rotation_euler=ROT, scale=scale)
    flat = flatten.flatten(_scene(node))
    fn = flat.nodes[0]
    assert (fn.absorbed_scale is not None) == absorbed
    pts = np.random.default_rng(2).uniform(-2, 2, size=(3000, 3)) + (0, 0, 1)
    field = reference.evaluate(flat, pts)
    # the same solid either way: the sign of the field agrees with the unabsorbed evaluation
    raw = catalog.get(kind).reference(_local(pts, fn.world), **node.param_dict)
    assert np.mean(np.sign(field) == np.sign(raw)) > 0.999
    if absorbed:
        assert fn.dist_factor == pytest.approx(1.0)
    if absorbed and fn.spec.exact:
        # outside, the exact distance is never below the bound of before (the local distance times
        # the smallest factor), and improves on it
        out = raw > 0
        assert (field[out] >= raw[out] * min(np.abs(scale)) - 1e-6).all()
        assert field[out].mean() > 1.05 * (raw[out] * min(np.abs(scale))).mean()


def test_a_sheared_frame_or_a_checker_keeps_the_scale_in_the_frame():
    child = make_node("c", "box", {"size": (1, 1, 1)}, rotation_euler=(0.0, 0.0, 0.6))
    sheared = make_node("group", "union", scale=(3.0, 1.0, 1.0), children=[child, make_node("s", "sphere")])
    fn = [f for f in flatten.flatten(_scene(sheared)).nodes if f.node.name == "c"][0]
    assert fn.absorbed_scale is None                # a rotated child under a stretched parent: a shear
    checker = make_node("b", "box", {"size": (1, 1, 1)}, scale=(3.0, 1.0, 1.0),
                        material=Material(checker_size=0.5))
    assert flatten.flatten(_scene(checker)).nodes[0].absorbed_scale is None


def test_editing_an_absorbed_box_repacks_its_scaled_parameters():
    plate = make_node("plate", "box", {"size": (1, 1, 1)}, location=(0, 0, 1), scale=(3.0, 0.01, 1.0))
    scene = _scene(plate, make_node("ball", "sphere", {"radius": 0.4}, location=(1, 0, 2)))
    cache = SceneCache()
    cache.prepare(scene)
    for change in (lambda n: n.with_params(size=(1.0, 2.0, 1.0)),
                   lambda n: dataclasses.replace(n, transform=dataclasses.replace(n.transform, scale=(3.0, 0.02, 1.0)))):
        scene = dataclasses.replace(scene, objects=(change(scene.objects[0]), scene.objects[1]))
        got = cache.prepare(scene)
        assert not got.rebuilt, "a size or scale edit compiled the code again"
        fresh = flatten.flatten(scene)
        pts = np.random.default_rng(3).uniform(-3, 3, size=(2000, 3))
        np.testing.assert_allclose(reference.evaluate(got.gen.flat, pts), reference.evaluate(fresh, pts),
                                   rtol=0, atol=1e-6)
        np.testing.assert_array_equal(got.data, codegen.generate(scene).pack(scene))


def test_a_sphere_scaled_unevenly_is_an_ellipsoid_and_stays_one():
    """Issue 24, item 8: a sphere scaled unevenly was traced with its field times the smallest factor,
    a halo of false surface around its rim (4 % of the frame at 100:1, studies/scale_ratio.py); as an
    ellipsoid of those radii it is 0.4 %. Scaled evenly again it stays an ellipsoid while the
    renderer remembers it (`reshaped`: equal radii are the sphere's exact distance), so an animated
    or undone scale compiles nothing; a sphere that was never stretched stays a sphere, rotated too."""
    ball = make_node("ball", "sphere", {"radius": 0.5}, location=(0, 0, 1), scale=(1.0, 1.0, 0.1))
    fn = flatten.flatten(_scene(ball)).nodes[0]
    assert fn.spec.name == "ellipsoid" and fn.param_values["size"] == pytest.approx((1.0, 1.0, 0.1))
    cache = SceneCache()
    cache.prepare(_scene(ball), reshaped=frozenset({"ball"}))
    even = dataclasses.replace(ball, transform=dataclasses.replace(ball.transform, scale=(0.5, 0.5, 0.5)))
    got = cache.prepare(_scene(even), reshaped=frozenset({"ball"}))
    assert not got.rebuilt and got.gen.flat.nodes[0].spec.name == "ellipsoid"
    pts = np.random.default_rng(4).uniform(-2, 2, size=(3000, 3)) + (0, 0, 1)
    np.testing.assert_allclose(reference.evaluate(got.gen.flat, pts),
                               np.linalg.norm(pts - (0, 0, 1), axis=1) - 0.25, atol=1e-6)
    turned = make_node("pebble", "sphere", {"radius": 0.5}, location=(0, 0, 1), rotation_euler=ROT, scale=(2, 2, 2))
    assert flatten.flatten(_scene(turned)).nodes[0].spec.name == "sphere"
    assert flatten.flatten(_scene(turned), reshaped=frozenset({"pebble"})).nodes[0].spec.name == "ellipsoid"


def test_the_renderer_remembers_a_stretched_sphere(renderer):
    from addon.gpu.renderer import program_compiles
    from addon.gpu.settings import ground_truth
    ball = make_node("Stretchy", "sphere", {"radius": 0.5}, location=(0, 0, 1), scale=(1.0, 1.0, 0.3))
    renderer.render(_scene(ball), ground_truth(), size=(24, 16))
    before = program_compiles()
    for scale in ((0.5, 0.5, 0.5), (1.0, 0.7, 0.3), (1.0, 1.0, 1.0)):
        ball = dataclasses.replace(ball, transform=dataclasses.replace(ball.transform, scale=scale))
        renderer.render(_scene(ball), ground_truth(), size=(24, 16))
    assert program_compiles() == before


@pytest.mark.parametrize("node, name, words", [
    (make_node("coin", "sphere", {"radius": 0.5}, scale=(1.0, 1.0, 1e-8)), "coin", "an Ellipsoid 1e+08 times longer"),
    (make_node("cigar", "ellipsoid", {"size": (1.0, 0.001, 0.001)}), "cigar", "an Ellipsoid 1e+03 times longer"),
    (make_node("ring", "torus", {"major_radius": 0.5, "minor_radius": 0.1}, scale=(1.0, 1.0, 0.001)), "ring",
     "stretches one axis 1e+03 times"),
    # a union has no frame: its operands carry its scale (the box takes it, the torus cannot)
    (make_node("group", "smooth_union", {"k": 0.1}, scale=(1.0, 500.0, 1.0),
               children=[make_node("t", "torus"), make_node("b", "box")]), "t", "stretches one axis 500 times"),
])
def test_a_stretch_past_what_renders_right_is_refused_in_one_line(node, name, words):
    """Beyond flatten.MAX_SCALE_RATIO the methods stop agreeing (culling cut the halo of a 1e-8
    squashed ball into a dark quad); such a frame, or an ellipsoid that long, is refused by name."""
    with pytest.raises(PresetError) as e:
        flatten.flatten(_scene(node))
    msg = str(e.value)
    assert "\n" not in msg and f"object '{name}'" in msg and words in msg and "100" in msg


def test_a_stretch_within_the_limit_and_a_null_scale_are_fine():
    ok = [make_node("ring", "torus", {"major_radius": 0.5, "minor_radius": 0.1}, scale=(1.0, 1.0, 0.011)),
          make_node("flat", "torus", scale=(1.0, 1.0, 0.0)),          # degenerate: nothing, as before
          make_node("cigar", "ellipsoid", {"size": (1.0, 0.011, 0.011)})]
    flat = flatten.flatten(_scene(*ok))
    assert [fn.is_empty for fn in flat.roots] == [False, True, False]


@pytest.mark.parametrize("kind", ["twist", "bend"])
def test_a_warp_steeper_than_renders_alike_is_refused_with_the_rate_it_allows(kind):
    """Issue 24, item 8: at rates up to the allowed 1,000 rad/m the tracers disagreed on up to 65 %
    of the surface; the slope (rate times the operands' radius) past the kind's max_slope is refused,
    naming the largest rate these operands allow, and that rate flattens."""
    box = make_node("b", "box", {"size": (0.6, 0.6, 1.6)})
    steep = make_node("w", kind, {"rate": 30.0}, children=[box])
    with pytest.raises(PresetError) as e:
        flatten.flatten(_scene(steep))
    msg = str(e.value)
    assert "\n" not in msg and "object 'w'" in msg and "lower its rate to" in msg
    allowed = float(msg.split("lower its rate to ")[1].split(" rad/m")[0])
    assert 10.0 < allowed < 30.0
    flatten.flatten(_scene(make_node("w", kind, {"rate": allowed * 0.999}, children=[box])))
    # the same slope at half the size is twice the rate: the limit follows the operands' size
    small = make_node("b", "box", {"size": (0.3, 0.3, 0.8)})
    flatten.flatten(_scene(make_node("w", kind, {"rate": 1.9 * allowed}, children=[small])))
