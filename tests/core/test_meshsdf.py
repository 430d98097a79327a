"""A mesh's signed distance grid (issue 26, item 1): by either builder (OpenVDB's distances or the
numpy builder Blender 4.2 uses) a mesh sphere and a mesh box are the analytic distances within half
a voxel over the band; the six-ray winding sign keeps the inside of a mesh with a hole (where
OpenVDB's own flood fill loses it), with self-intersections and with its faces turned inside out; an
open mesh is a shell of the chosen thickness."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from addon.core import grids, meshfile, meshsdf
from addon.core.errors import SDFError
from addon.studies.sample_assets import ico_sphere


def _builders():
    return ["numpy"] + (["openvdb"] if grids.openvdb_available() else [])


def _box_mesh(half):
    hx, hy, hz = half
    v = np.array([[x, y, z] for x in (-hx, hx) for y in (-hy, hy) for z in (-hz, hz)], dtype=np.float64)
    # outward-facing triangles of the 8 corners (index = 4 * (x > 0) + 2 * (y > 0) + (z > 0))
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    f = [(a, b, c) for a, b, c, d in quads] + [(a, c, d) for a, b, c, d in quads]
    return v, np.array(f, dtype=np.int64)


def _sd_box(p, half):
    q = np.abs(p) - np.asarray(half)
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def _band_points(g, exact, n=6000, seed=0):
    """Points where the exact distance is within the band less a voxel (where the grid holds it)."""
    rng = np.random.default_rng(seed)
    p = rng.uniform(g.lo, g.hi, (40 * n, 3))
    d = exact(p)
    return p[np.abs(d) < g.band - g.voxel][:n]


@pytest.mark.parametrize("builder", _builders())
def test_a_mesh_sphere_and_box_are_the_analytic_distances_within_half_a_voxel(builder):
    v, f = ico_sphere(1.0, 5)
    g = grids.from_mesh(v, f, 48, builder=builder)
    sphere = lambda p: np.linalg.norm(p, axis=1) - 1.0          # noqa: E731
    pts = _band_points(g, sphere)
    # the ico sphere's flat faces lie up to 1 - cos(edge / 2) inside the sphere
    facet = 1.0 - np.cos(np.arccos(np.clip(np.dot(v[f[:, 0]][0], v[f[:, 1]][0]), -1, 1)) / 2)
    assert np.abs(g.sample(pts) - sphere(pts)).max() < 0.5 * g.voxel + facet
    half = (0.9, 0.5, 0.3)
    vb, fb = _box_mesh(half)
    g = grids.from_mesh(vb, fb, 40, builder=builder)
    box = lambda p: _sd_box(p, half)                            # noqa: E731
    pts = _band_points(g, box)
    err = np.abs(g.sample(pts) - box(pts))
    assert err.max() < 0.5 * g.voxel, err.max() / g.voxel
    # the same silhouette: every node's sign is the box's, but for nodes on its faces
    ijk = np.indices(g.shape).reshape(3, -1).T
    nodes = g.origin + ijk * g.voxel
    exact = box(nodes)
    away = np.abs(exact) > 1e-9
    assert (np.sign(g.values.reshape(-1)[away]) == np.sign(exact[away])).all()


def test_the_numpy_builder_is_the_brute_force_distance_in_the_band():
    v, f = meshfile.read_mesh(Path(__file__).resolve().parents[2] / "presets" / "assets" / "rock.ply")
    ext = float(np.max(v.max(axis=0) - v.min(axis=0)))
    h = ext / 40
    origin = v.min(axis=0) - 4 * h
    shape = tuple(int(s) for s in np.ceil((v.max(axis=0) - v.min(axis=0)) / h) + 9)
    u = meshsdf.unsigned_distance(v, f, origin, h, shape, 3.0)
    rng = np.random.default_rng(2)
    ijk = np.argwhere(u < 3.0 * h)
    ijk = ijk[rng.choice(len(ijk), 200, replace=False)]
    pts = origin + ijk * h
    brute = np.array([meshsdf.point_triangle_distance(np.repeat(p[None], len(f), 0), v[f[:, 0]], v[f[:, 1]],
                                                      v[f[:, 2]]).min() for p in pts])
    err = u[tuple(ijk.T)] - brute
    # the closest triangle passed between neighbours is a triangle's distance (never below the
    # nearest one's) and, at this coarse grid, off by a few hundredths of a voxel at about 1 % of nodes
    assert err.min() > -1e-9 * h and err.max() < 0.05 * h and (err > 1e-9 * h).mean() < 0.03


def _holed_sphere(cut=0.97):
    v, f = ico_sphere(1.0, 4)
    top = v[f].mean(axis=1)[:, 2] > cut
    assert 10 < top.sum() < 0.02 * len(f)
    return v, f[~top]


def test_a_mesh_with_a_hole_keeps_its_inside_where_openvdbs_flood_fill_loses_it():
    v, f = _holed_sphere()
    inside = np.array([[0.0, 0.0, 0.0], [0.3, -0.2, 0.5], [0.0, 0.0, -0.9]])
    for builder in _builders():
        g = grids.from_mesh(v, f, 48, builder=builder)
        assert (g.sample(inside) < 0).all(), builder
        assert g.sample(np.array([[0.0, 0.0, 1.4], [1.3, 0.0, 0.0]])).min() > 0
    if grids.openvdb_available():                   # why: OpenVDB's own sign floods in through the hole
        from addon.core.vdb import openvdb
        vdb = openvdb()
        raw = vdb.FloatGrid.createLevelSetFromPolygons(v.astype(np.float32), triangles=f.astype(np.uint32),
                                                        transform=vdb.createLinearTransform(2.0 / 48), halfWidth=3.0)
        assert raw.getConstAccessor().getValue((0, 0, 0)) > 0


def test_self_intersections_and_inverted_faces_keep_an_inside():
    v, f = ico_sphere(1.0, 4)
    both_v = np.concatenate([v, v + (0.9, 0.0, 0.0)])
    both_f = np.concatenate([f, f + len(v)])                  # two overlapping shells, one mesh
    g = grids.from_mesh(both_v, both_f, 48)
    pts = np.array([[0.45, 0.0, 0.0], [-0.5, 0.0, 0.0], [1.4, 0.0, 0.0], [0.45, 0.0, 0.8]])
    assert (g.sample(pts) < 0).all()
    assert g.sample(np.array([[0.45, 0.0, 1.0], [-1.2, 0.0, 0.0]])).min() > 0
    flipped = grids.from_mesh(v, f[:, ::-1], 32)               # normals inward
    assert flipped.sample(np.zeros((1, 3)))[0] < 0 and flipped.sample(np.array([[0, 0, 1.3]]))[0] > 0


def test_the_ray_winding_numbers_of_a_closed_mesh_agree_and_count_overlaps():
    v, f = ico_sphere(1.0, 3)
    h = 2.6 / 26
    origin = np.full(3, -1.3)
    w = meshsdf.ray_windings(v, f, origin, h, (27, 27, 27))
    r = np.linalg.norm(origin + np.indices((27, 27, 27)).reshape(3, -1).T * h, axis=1).reshape(27, 27, 27)
    off = (r < 0.9) | (r > 1.05)                               # (a node on a vertex is on the surface)
    assert (w[:, off] == w[0][off]).all()                      # six rays, one answer
    assert (w[0][r < 0.9] == 1).all() and (w[0][r > 1.05] == 0).all()
    two = meshsdf.ray_windings(np.concatenate([v, v]), np.concatenate([f, f + len(v)]), origin, h, (27, 27, 27))
    assert (two[3][r < 0.9] == 2).all()


def test_an_open_mesh_is_a_shell_of_the_chosen_thickness():
    sheet = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=np.float64)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    g = grids.from_mesh(sheet, f, 32, shell=0.2)
    d = g.sample(np.array([[0.0, 0.0, 0.0], [0.2, 0.3, 0.05], [0.0, 0.0, 0.1], [0.0, 0.0, -0.25]]))
    assert d[0] == pytest.approx(-0.1, abs=1e-6) and d[1] == pytest.approx(-0.05, abs=1e-6)
    assert d[2] == pytest.approx(0.0, abs=1e-6) and d[3] == pytest.approx(0.15, abs=1e-6)
    thin = grids.from_mesh(sheet, f, 32)                       # 0: two voxels thick
    assert thin.sample(np.zeros((1, 3)))[0] == pytest.approx(-thin.voxel, abs=1e-6)


def test_bad_meshes_are_one_clear_error():
    v, f = ico_sphere(1.0, 1)
    with pytest.raises(SDFError, match="names vertex"):
        grids.from_mesh(v, f + len(v), 16)
    with pytest.raises(SDFError, match="not finite"):
        grids.from_mesh(np.where(v > 0.5, np.nan, v), f, 16)
    with pytest.raises(SDFError, match="no faces"):
        grids.from_mesh(v, f[:0], 16)


def test_without_openvdb_a_mesh_node_still_builds_with_numpy(monkeypatch):
    """Blender 4.2's bpy has no OpenVDB module: the numpy builder takes over, same surface."""
    v, f = ico_sphere(1.0, 4)
    monkeypatch.setattr(grids, "openvdb_available", lambda: False)
    g = grids.from_mesh(v, f, 32)
    assert g.sample(np.zeros((1, 3)))[0] < 0
    pts = ico_sphere(1.0, 2)[0] * np.array([[1.05], [0.95]] * 81)[:162]
    assert np.abs(g.sample(pts) - (np.linalg.norm(pts, axis=1) - 1.0)).max() < 0.5 * g.voxel + 0.01


def test_an_edited_meshs_grid_is_built_aside_while_its_last_grid_stays():
    """The live preview's mode: the first grid of a mesh is built when asked for; an edit's new grid
    on a thread of its own, the last one answering meanwhile; a finished build names the mesh to read
    again, and is taken in only by publish (the GL thread, before it reads a scene)."""
    v, f = ico_sphere(1.0, 3)
    grids.background_builds(True)
    try:
        first = grids.mesh_grid(grids.remember_mesh("Rock: big", v, f), 24)       # (a colon in a name)
        edited = grids.remember_mesh("Rock: big", v * 1.5, f)
        assert grids.mesh_grid(edited, 24) is first              # the last grid stays ...
        grids._BACKGROUND.wait()
        assert grids.grids_ready() == {"Rock: big"} and grids.grids_ready() == set()      # read it again ...
        assert grids.mesh_grid(edited, 24) is first              # ... the last grid until it is published
        assert grids.publish_grids() == 1
        new = grids.mesh_grid(edited, 24)
        probe = np.array([[0.0, 0.0, 1.25]])                     # inside the edited ball, outside the first
        assert new is not first and new.sample(probe)[0] < 0 < first.sample(probe)[0]
        # a build that fails says so where the grid is next asked for
        broken = grids.remember_mesh("Rock: big", v * 2.0, np.concatenate([f, [[0, 1, len(v) + 7]]]))
        assert grids.mesh_grid(broken, 24) is new
        grids._BACKGROUND.wait()
        with pytest.raises(SDFError, match="names vertex"):
            grids.mesh_grid(broken, 24)
    finally:
        grids.background_builds(False)
    # off: built when asked for
    assert grids.mesh_grid(grids.remember_mesh("Rock", v * 0.5, f), 24).sample(np.array([[0.0, 0.0, 0.75]]))[0] > 0
