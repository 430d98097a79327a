"""Sampled kinds (issue 26): a mesh (PLY/OBJ) and an OpenVDB level set as SDF primitives, sampled
by the shader from the scene's grid atlas: the GLSL field is the numpy reference's, a mesh sphere is
the sphere's distance within half a voxel and draws its silhouette, it blends with primitives,
moving it or changing its resolution compiles nothing, and a bake read back as a vdb node is the
same surface."""
from __future__ import annotations

import numpy as np
import pytest

from addon.core import reference
from addon.core.scene import Scene, make_node
from addon.gpu.renderer import program_compiles
from addon.gpu.settings import TraceSettings


def _vdb_or_skip():
    from addon.core.errors import SDFError
    from addon.core.vdb import openvdb
    try:
        openvdb()
    except SDFError as e:
        pytest.skip(f"missing: {e}")


@pytest.fixture(scope="module")
def ball_ply(tmp_path_factory):
    from addon.studies.sample_assets import ico_sphere, write_ply
    v, f = ico_sphere(0.8, 4)
    return write_ply(tmp_path_factory.mktemp("mesh") / "ball.ply", v, f)


def _shell(pts, centre, r):
    return np.abs(np.linalg.norm(pts - centre, axis=1) - r)


@pytest.mark.parametrize("layout", ["written", "instanced"])
def test_a_mesh_sphere_in_glsl_is_the_spheres_distance_and_the_references(renderer, ball_ply, layout):
    centre = np.array([0.2, -0.1, 1.0])
    scene = Scene(objects=(make_node("rock", "mesh", {"file": str(ball_ply), "resolution": 64},
                                     location=tuple(centre)),))
    rng = np.random.default_rng(4)
    d = rng.normal(size=(3000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    pts = centre + d * rng.uniform(0.75, 0.85, (3000, 1))          # within 2 voxels: the band
    gl = renderer.evaluate(scene, pts, settings=TraceSettings(layout=layout)).astype(np.float64)
    ref = reference.evaluate(scene, pts)
    np.testing.assert_allclose(gl, ref, atol=1e-5)
    # (the field a tracer steps by is the grid's distance over its Lipschitz bound, sqrt(3))
    voxel = 1.6 / 64
    assert np.abs(gl * np.sqrt(3.0) - (np.linalg.norm(pts - centre, axis=1) - 0.8)).max() < 0.5 * voxel


def test_a_mesh_sphere_draws_the_spheres_silhouette(renderer, ball_ply):
    from addon.eval.metrics import missed_surface
    ground = make_node("ground", "plane")
    mesh = Scene(objects=(make_node("rock", "mesh", {"file": str(ball_ply), "resolution": 64},
                                    location=(0, 0, 1)), ground))
    ball = Scene(objects=(make_node("ball", "sphere", {"radius": 0.8}, location=(0, 0, 1)), ground))
    a = renderer.render(ball, size=(96, 54))
    b = renderer.render(mesh, size=(96, 54))
    assert missed_surface(a.depth, b.depth).mean() < 0.01 and missed_surface(b.depth, a.depth).mean() < 0.01
    assert b.stats.nan_pixels == 0


def test_a_smooth_union_of_a_mesh_and_a_box_is_the_references(renderer, ball_ply):
    blend = make_node("blend", "smooth_union", {"k": 0.3}, children=[
        make_node("rock", "mesh", {"file": str(ball_ply), "resolution": 48}, location=(0, 0, 1)),
        make_node("block", "box", {"size": (1.0, 1.0, 1.0)}, location=(0.8, 0, 0.8), rotation_euler=(0.2, 0.3, 0))])
    scene = Scene(objects=(blend,))
    pts = np.random.default_rng(6).uniform((-1.5, -1.5, -0.5), (2.0, 1.5, 2.5), (4000, 3))
    gl = renderer.evaluate(scene, pts).astype(np.float64)
    np.testing.assert_allclose(gl, reference.evaluate(scene, pts), atol=2e-5)


def test_moving_a_mesh_or_changing_its_resolution_compiles_nothing(renderer, ball_ply):
    def scene(x, res):
        return Scene(objects=(make_node("rock", "mesh", {"file": str(ball_ply), "resolution": res},
                                        location=(x, 0, 1)), make_node("ground", "plane")))
    renderer.render(scene(0.0, 32), size=(48, 27))
    before = program_compiles()
    for x, res in ((0.3, 32), (0.6, 48), (0.1, 24)):
        frame = renderer.render(scene(x, res), size=(48, 27))
        assert frame.hit.mean() > 0.2
    assert program_compiles() == before


def test_a_baked_vdb_read_back_by_a_vdb_node_is_the_same_surface(renderer, tmp_path):
    _vdb_or_skip()
    from addon.core import vdb as vdbfile
    from addon.eval.metrics import missed_surface
    from addon.gpu.sampling import bake_volume
    ball = Scene(objects=(make_node("ball", "torus", {"major_radius": 0.6, "minor_radius": 0.25},
                                    location=(0, 0, 1), rotation_euler=(1.2, 0, 0)),))
    bake = bake_volume(ball, 64, renderer)
    path = vdbfile.write_vdb(tmp_path / "ring.vdb", bake.band, bake.band_colours)
    back = Scene(objects=(make_node("ring", "vdb", {"file": str(path), "grid": "surface"}),))
    pts = np.random.default_rng(8).uniform((-1, -1, 0), (1, 1, 2), (3000, 3))
    near = np.abs(reference.evaluate(ball, pts)) < 2 * bake.grid.voxel
    got = renderer.evaluate(back, pts).astype(np.float64) * np.sqrt(3.0)     # (its step factor)
    assert np.abs(got[near] - reference.evaluate(ball, pts)[near]).max() < bake.grid.voxel
    a, b = renderer.render(ball, size=(96, 54)), renderer.render(back, size=(96, 54))
    assert missed_surface(a.depth, b.depth).mean() < 0.01


def test_a_preset_names_its_mesh_relative_to_itself_through_both_paths(tmp_path, ball_ply):
    import json
    import shutil
    from tests.helpers import render_through_both_paths, run_main
    shutil.copy(ball_ply, tmp_path / "rock.ply")
    preset = {"format": "sdf-preview-preset", "version": 1, "name": "Rock",
              "camera": {"location": [0, -5, 1.5], "rotation_euler": [1.35, 0, 0]},
              "render": {"resolution": [48, 27]},
              "objects": [{"name": "Rock", "kind": "mesh", "params": {"file": "rock.ply", "resolution": 32},
                           "location": [0, 0, 1]}, {"name": "Ground", "kind": "plane"}]}
    (tmp_path / "rock.json").write_text(json.dumps(preset))
    a, b = render_through_both_paths(tmp_path / "rock.json", tmp_path)
    assert (a < 1e9).mean() > 0.2 and np.array_equal(a < 1e9, b < 1e9)
    # a missing file is one line naming it
    preset["objects"][0]["params"]["file"] = "gone.ply"
    (tmp_path / "gone.json").write_text(json.dumps(preset))
    code, _, err = run_main("render", "--preset", tmp_path / "gone.json", "--no-blender", "--out", tmp_path / "g.exr")
    assert code == 2 and "gone.ply: no such file" in err and err.count("\n") == 1


def test_a_saved_preset_names_its_files_relative_to_itself_where_they_lie_near_it(tmp_path, ball_ply):
    """Loading resolves a node's file against the preset's folder; saving names it relative again
    (in the folder, below it, or beside it), so the folder moves to a farm whole. A file elsewhere
    stays absolute."""
    import json
    import shutil
    from addon.core import preset
    (tmp_path / "scenes").mkdir()
    (tmp_path / "assets").mkdir()
    shutil.copy(ball_ply, tmp_path / "assets" / "rock.ply")
    shutil.copy(ball_ply, tmp_path / "scenes" / "near.ply")
    doc = {"format": "sdf-preview-preset", "version": 1, "name": "Rocks", "camera": {"location": [0, -5, 1]},
           "objects": [{"name": "Rock", "kind": "mesh", "params": {"file": "../assets/rock.ply", "resolution": 16}},
                       {"name": "Near", "kind": "mesh", "params": {"file": "near.ply", "resolution": 16}},
                       {"name": "Far", "kind": "mesh", "params": {"file": str(ball_ply), "resolution": 16}}]}
    src = tmp_path / "scenes" / "rocks.json"
    src.write_text(json.dumps(doc))
    scene = preset.load(src)
    assert {n.param_dict["file"] for n in scene.objects} >= {str((tmp_path / "assets" / "rock.ply").resolve())}
    out = preset.save(scene, tmp_path / "scenes" / "again.json")
    files = {o["name"]: o["params"]["file"] for o in json.loads(out.read_text())["objects"]}
    assert files["Rock"] == "../assets/rock.ply" and files["Near"] == "near.ply"
    assert files["Far"] == str(ball_ply)            # (pytest's folder for the module: not near the preset)
    # the folder moved elsewhere still renders: the files came with it
    moved = shutil.copytree(tmp_path, tmp_path.parent / (tmp_path.name + "_moved"))
    back = preset.load(moved / "scenes" / "again.json")
    assert next(n for n in back.objects if n.name == "Rock").param_dict["file"] == \
        str((moved / "assets" / "rock.ply").resolve())


def test_a_smooth_union_of_a_mesh_and_a_box_against_the_brute_force_blend_of_their_distances(renderer, ball_ply):
    """Against the truth, not the grid's twin: the mesh's distance by brute force (every triangle; the
    inside behind every face's plane, the mesh being a convex ball) smooth-unioned with the box's.
    Where the blend does not act the surface is the truth's within half a voxel; in the fillet within
    three quarters of one: the blend reads the grid's field times its step factor 1/sqrt(3), as it
    reads every kind's field times its own, which reshapes the fillet a little (measured: 0.55 voxel
    at k = 0.3, where the blend of the step-scaled distances is the GLSL's within 4e-4 m)."""
    from addon.core import meshfile, meshsdf
    from addon.core.kinds.operators import op_smooth_union
    v, f = meshfile.read_mesh(ball_ply)
    k, res = 0.3, 48
    rock = make_node("rock", "mesh", {"file": str(ball_ply), "resolution": res}, location=(0, 0, 1))
    block = make_node("block", "box", {"size": (1.0, 1.0, 1.0)}, location=(0.8, 0, 0.8))
    scene = Scene(objects=(make_node("blend", "smooth_union", {"k": k}, children=[rock, block]),))
    pts = np.random.default_rng(8).uniform((-1.2, -1.2, -0.2), (1.6, 1.2, 2.2), (3000, 3))
    q = pts - (0, 0, 1)                                  # (in the rock's frame)
    dm = np.array([meshsdf.point_triangle_distance(np.repeat(x[None], len(f), 0), v[f[:, 0]], v[f[:, 1]],
                                                   v[f[:, 2]]).min() for x in q])
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    n *= np.sign(np.einsum("ij,ij->i", n, v[f[:, 0]]))[:, None]           # outward (the ball is convex)
    inside = (q @ n.T - np.einsum("ij,ij->i", n, v[f[:, 0]])).max(axis=1) < 0
    dm = np.where(inside, -dm, dm)
    bq = np.abs(pts - (0.8, 0, 0.8)) - 0.5
    db = np.linalg.norm(np.maximum(bq, 0), axis=1) + np.minimum(bq.max(axis=1), 0)
    truth = op_smooth_union(dm, db, k)
    voxel = float(np.max(v.max(axis=0) - v.min(axis=0))) / res
    gl = renderer.evaluate(scene, pts).astype(np.float64)
    wrong = np.sign(gl) != np.sign(truth)               # points the two surfaces put on different sides
    fillet = (np.abs(dm - db) < k) | (np.abs(dm / np.sqrt(3.0) - db) < k)     # the truth's, the GLSL's
    assert (np.abs(truth) < 2 * voxel).sum() > 100
    assert np.abs(truth[wrong & ~fillet]).max(initial=0) < 0.5 * voxel
    assert np.abs(truth[wrong & fillet]).max(initial=0) < 0.75 * voxel


@pytest.mark.parametrize("layout", ["written", "instanced"])
def test_a_mesh_under_a_repetition_in_a_colour_blend_with_culling_and_bounds(renderer, ball_ply, layout):
    """A mesh is a primitive like any other to the operators around it: repeated by a domain operator,
    smooth-unioned with a box whose colour blends into its own, its field the reference's under the
    repetition, and culling and bounds in map() changing nothing in the picture."""
    from addon.core.scene import Camera, Light, Material
    from addon.eval.metrics import compare_frames
    red, blue = Material(color=(0.9, 0.1, 0.1)), Material(color=(0.1, 0.1, 0.9))
    blend = make_node("blend", "smooth_union", {"k": 0.4}, children=[
        make_node("rock", "mesh", {"file": str(ball_ply), "resolution": 32}, material=red),
        make_node("block", "box", {"size": (0.9, 0.9, 0.9)}, location=(0.7, 0, 0), material=blue)])
    rep = make_node("rep", "repeat", {"spacing": (3.0, 0.0, 0.0), "count": (3, 0, 0)}, location=(0, 0, 1),
                    children=[blend])
    scene = Scene(objects=(rep, make_node("ground", "plane")), lights=(Light(type="SUN"),),
                  camera=Camera(location=(0.0, -9.0, 4.0), rotation_euler=(1.2, 0.0, 0.0), lens=35.0))
    pts = np.random.default_rng(9).uniform((-5, -1.5, -0.2), (5, 1.5, 2.2), (3000, 3))
    np.testing.assert_allclose(renderer.evaluate(scene, pts, settings=TraceSettings(layout=layout)).astype(np.float64),
                               reference.evaluate(scene, pts), atol=2e-5)
    plain = renderer.render(scene, TraceSettings(layout=layout), size=(96, 54))
    rgb = plain.rgba[..., :3][plain.depth < 1e9]
    # where the blend mixes them, a surface is neither the rock's red nor the box's blue
    assert ((rgb[:, 0] > 0.05) & (rgb[:, 2] > 0.05) & (np.abs(rgb[:, 0] - rgb[:, 2]) < 0.5 * rgb.max())).any()
    if layout == "written":
        for extra in ({"cull": True}, {"bounds": True}):
            other = renderer.render(scene, TraceSettings(layout=layout, **extra), size=(96, 54))
            m = compare_frames(plain, other)     # (as tests/gpu/test_culling.py holds the paper scenes)
            assert np.array_equal(other.hit, plain.hit) and m["psnr"] >= 35, (extra, m)


def test_a_meshs_band_reaches_as_far_as_the_blend_above_it_reads(ball_ply):
    """The band holds distances as far out as a smooth blend (or a rounding) above the mesh reads its
    field: its half width grows with k, at least 3 voxels and at most 32."""
    from addon.core.flatten import flatten
    from addon.core.grids import MAX_HALF_WIDTH

    def grid(k, res=32, scale=1.0):
        rock = make_node("rock", "mesh", {"file": str(ball_ply), "resolution": res}, scale=(scale,) * 3)
        tree = make_node("blend", "smooth_union", {"k": k}, children=[rock, make_node("b", "sphere", {"radius": 0.2})])
        return next(fn for fn in flatten(Scene(objects=(tree,))).nodes if fn.grid is not None).grid
    alone = grid(0.0)
    assert alone.band == pytest.approx(3 * alone.voxel)
    for k in (0.2, 0.5):
        g = grid(k)
        assert g.band >= k and g.band <= k + 3 * g.voxel
    # a scaled mesh reads its field in its own units: the band reaches k / scale there
    assert grid(0.3, scale=2.0).band >= 0.15
    wide = grid(5.0)
    assert wide.band == pytest.approx(MAX_HALF_WIDTH * wide.voxel)
