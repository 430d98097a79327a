"""Baking (issue 16): meshes of analytic shapes against their true surfaces, the OpenVDB round trip,
vertex colours, and the mesh command's bad input."""
from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

from addon.core import meshfile, meshing
from addon.core.scene import Material, Scene, make_node
from addon.gpu.sampling import bake_mesh, bake_volume

CENTRE = np.array([0.21, -0.13, 0.37])        # off the grid's symmetry on purpose
BOX_HALF = np.array([0.8, 0.55, 0.45])
SPHERE_R = 1.0
TORUS_R, TORUS_r = 1.0, 0.3


def _scene(kind, params, **kw):
    return Scene(name=kind, objects=(make_node("A", kind, params, location=tuple(CENTRE), **kw),))


def sphere_sdf(p):
    return np.linalg.norm(p - CENTRE, axis=1) - SPHERE_R


def box_sdf(p):
    q = np.abs(p - CENTRE) - BOX_HALF
    return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)


def torus_sdf(p):
    q = p - CENTRE
    return np.hypot(np.hypot(q[:, 0], q[:, 1]) - TORUS_R, q[:, 2]) - TORUS_r


SHAPES = {
    "sphere": (("sphere", {"radius": SPHERE_R}), sphere_sdf, 4 / 3 * math.pi * SPHERE_R ** 3),
    "box": (("box", {"size": list(2 * BOX_HALF)}), box_sdf, float(np.prod(2 * BOX_HALF))),
    "torus": (("torus", {"major_radius": TORUS_R, "minor_radius": TORUS_r}), torus_sdf,
              2 * math.pi ** 2 * TORUS_R * TORUS_r ** 2),
}


@pytest.fixture(scope="module")
def baked(renderer):
    cache = {}

    def get(name, resolution):
        if (name, resolution) not in cache:
            (kind, params), _sdf, _vol = SHAPES[name]
            cache[name, resolution] = bake_mesh(_scene(kind, params), resolution, renderer)
        return cache[name, resolution]
    return get


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_vertices_on_the_true_surface_and_closed(baked, name):
    bake = baked(name, 64)
    mesh = bake.mesh
    _kind, sdf, _vol = SHAPES[name]
    err = np.abs(sdf(mesh.vertices)) / mesh.voxel
    assert len(mesh.vertices) > 1000
    assert err.max() < 0.05, f"{name}: a vertex {err.max():.4f} voxel off the surface"
    assert meshing.boundary_edge_count(mesh.faces) == 0


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_volume_at_128_voxels(baked, name):
    """The issue's bound, 1 % at 128 voxels across (each of these bakes takes a few seconds here)."""
    bake = baked(name, 128)
    mesh = bake.mesh
    _kind, _sdf, true = SHAPES[name]
    if name != "box":       # (a box fills its grid: its band is a thick share of it)
        # coarse to fine: the band costs far fewer evaluations than the dense grid would
        assert bake.band.evaluations < 0.5 * np.prod(bake.grid.shape)
    assert meshing.boundary_edge_count(mesh.faces) == 0
    assert abs(meshing.mesh_volume(mesh.vertices, mesh.faces) / true - 1) < 0.01


def _segment_distance(points, a, b):
    """Distance from each point to the nearest of the segments a-b."""
    best = np.full(len(points), np.inf)
    ab = b - a
    L2 = np.maximum((ab * ab).sum(1), 1e-30)
    for i, p in enumerate(points):
        t = np.clip(((p - a) * ab).sum(1) / L2, 0, 1)
        best[i] = np.linalg.norm(a + t[:, None] * ab - p, axis=1).min()
    return best


def test_box_keeps_its_corners_and_edges(baked):
    mesh = baked("box", 64).mesh
    h = mesh.voxel
    corners = np.array([CENTRE + BOX_HALF * np.array(s) for s in itertools.product((-1, 1), repeat=3)])
    near = np.array([np.linalg.norm(mesh.vertices - c, axis=1).min() for c in corners]) / h
    assert near.max() < 0.1, f"a corner's nearest vertex is {near.max():.3f} voxel away"
    # points along the 12 edges: the mesh (its edges) passes within 10 % of a voxel of each
    pts = []
    for axis in range(3):
        others = [a for a in range(3) if a != axis]
        for s in itertools.product((-1, 1), repeat=2):
            for t in np.linspace(-0.9, 0.9, 7):
                q = np.zeros(3)
                q[axis] = t * BOX_HALF[axis]
                q[others[0]], q[others[1]] = s[0] * BOX_HALF[others[0]], s[1] * BOX_HALF[others[1]]
                pts.append(CENTRE + q)
    pts = np.array(pts)
    edges = np.unique(np.sort(meshing.vertex_edges(mesh.faces), axis=1), axis=0)
    a, b = mesh.vertices[edges[:, 0]], mesh.vertices[edges[:, 1]]
    keep = np.minimum(np.linalg.norm(a[:, None] - pts[None], axis=2).min(1),
                      np.linalg.norm(b[:, None] - pts[None], axis=2).min(1)) < 3 * h
    d = _segment_distance(pts, a[keep], b[keep]) / h
    assert d.max() < 0.1, f"an edge point is {d.max():.3f} voxel from the mesh"


def test_without_sharpening_the_box_loses_its_corners(renderer):
    """The QEF step is what keeps them: marching cubes plus projection alone cut the corners."""
    bake = bake_mesh(_scene("box", {"size": list(2 * BOX_HALF)}), 64, renderer, sharp=False)
    corners = np.array([CENTRE + BOX_HALF * np.array(s) for s in itertools.product((-1, 1), repeat=3)])
    near = np.array([np.linalg.norm(bake.mesh.vertices - c, axis=1).min() for c in corners]) / bake.mesh.voxel
    assert near.max() > 0.1


def test_vertex_colours_follow_the_nearest_primitive(renderer):
    red, blue = (0.9, 0.1, 0.05), (0.05, 0.2, 0.95)
    scene = Scene(name="two", objects=(
        make_node("Red", "sphere", {"radius": 0.6}, location=(-0.7, 0, 0), material=Material(color=red)),
        make_node("Blue", "box", {"size": [1.0, 1.0, 1.0]}, location=(0.75, 0, 0), material=Material(color=blue)),
    ))
    mesh = bake_mesh(scene, 48, renderer).mesh
    d_red = np.linalg.norm(mesh.vertices - [-0.7, 0, 0], axis=1) - 0.6
    q = np.abs(mesh.vertices - [0.75, 0, 0]) - 0.5
    d_blue = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(1), 0)
    want = np.where((d_red < d_blue)[:, None], red, blue)
    clear = np.abs(d_red - d_blue) > mesh.voxel        # away from where the two touch
    assert clear.sum() > 0.9 * len(clear)
    assert np.abs(mesh.colors[clear] - want[clear]).max() < 1e-3
    assert meshing.boundary_edge_count(mesh.faces) == 0


def test_mesh_files_round_trip(tmp_path, baked):
    mesh = baked("sphere", 64).mesh
    meshfile.write_mesh(tmp_path / "s.ply", mesh)
    back = meshfile.read_ply(tmp_path / "s.ply")
    assert np.abs(back.vertices - mesh.vertices).max() < 1e-5
    assert (back.faces == mesh.faces).all()
    meshfile.write_mesh(tmp_path / "s.obj", mesh)
    lines = (tmp_path / "s.obj").read_text().splitlines()
    v = [l for l in lines if l.startswith("v ")]
    f = [l for l in lines if l.startswith("f ")]
    assert len(v) == len(mesh.vertices) and len(f) == len(mesh.faces)
    assert len(v[0].split()) == 7                       # v x y z r g b
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.obj", "s.ply"]   # no temp file left


def test_vdb_sphere_round_trips(tmp_path, renderer):
    from addon.core import vdb as vdbfile
    vdb = vdbfile.openvdb()
    scene = _scene("sphere", {"radius": SPHERE_R})
    bake = bake_volume(scene, 64, renderer)
    path = vdbfile.write_vdb(tmp_path / "s.vdb", bake.band, bake.band_colours)
    grids, _meta = vdb.readAll(str(path))
    by_name = {g.name: g for g in grids}
    assert set(by_name) == {"surface", "Cd"}
    surface = by_name["surface"]
    h = bake.grid.voxel
    assert surface.gridClass == vdb.GridClass.LEVEL_SET
    assert surface.background == pytest.approx(3 * h, rel=1e-6)
    assert surface.transform.voxelSize()[0] == pytest.approx(h)
    # every active voxel: the stored value is the field at that voxel's world position
    acc = surface.getConstAccessor()
    ijk = np.array([(i, j, k) for i, j, k in itertools.islice(
        ((it.min[0], it.min[1], it.min[2]) for it in surface.citerOnValues()), 0, None, 7)])
    assert len(ijk) > 500
    stored = np.array([acc.getValue(tuple(map(int, c))) for c in ijk])
    world = np.array([surface.transform.indexToWorld(tuple(map(float, c))) for c in ijk])
    assert np.abs(world - bake.grid.points(ijk)).max() < 1e-9
    field = renderer.evaluate(scene, world)
    assert np.abs(stored - field).max() <= 1e-4 * h
    assert np.abs(stored - sphere_sdf(world)).max() < 1e-2 * h     # and the field is the sphere's distance
    assert np.abs(stored).max() < 3 * h
    # inside and far outside: the background with the right sign (flood-filled)
    i0 = tuple(int(v) for v in np.round((CENTRE - bake.grid.origin) / h))
    assert acc.getValue(i0) == pytest.approx(-3 * h, rel=1e-6)
    assert acc.getValue((0, 0, 0)) == pytest.approx(3 * h, rel=1e-6)
    cd = by_name["Cd"]
    assert cd.activeVoxelCount() > 0


def _run(tmp_path, *args):
    from tests.helpers import run_main
    before = sorted(p.name for p in tmp_path.iterdir())
    code, out, err = run_main("mesh", *args)
    after = sorted(p.name for p in tmp_path.iterdir())
    return code, err, before, after


@pytest.mark.parametrize("args, says", [
    (("--resolution", "0"), "resolution 0"),
    (("--resolution", "100000"), "resolution 100000"),
    (("--resolution", "x"), "invalid int"),
])
def test_bad_resolution(tmp_path, args, says):
    code, err, before, after = _run(tmp_path, "--preset", "primitives", *args, "--out", tmp_path / "x.ply")
    assert code == 2 and says in err and len(err.strip().splitlines()) == 1
    assert before == after


@pytest.mark.parametrize("out, says", [("missing/x.ply", "does not exist"), ("x.stl", "unsupported extension"),
                                       ("folder.ply", "is a folder")])
def test_bad_output(tmp_path, out, says):
    (tmp_path / "folder.ply").mkdir()
    code, err, before, after = _run(tmp_path, "--preset", "primitives", "--resolution", "16", "--out", tmp_path / out)
    assert code == 2 and says in err and len(err.strip().splitlines()) == 1
    assert before == after


def test_empty_tree(tmp_path):
    preset = tmp_path / "empty.json"
    preset.write_text(json.dumps({"format": "sdf-preview-preset", "version": 1, "name": "Empty", "objects": []}))
    code, err, before, after = _run(tmp_path, "--preset", preset, "--resolution", "16", "--out", tmp_path / "x.ply")
    assert code == 2 and "empty" in err and len(err.strip().splitlines()) == 1
    assert before == after


def test_only_unbounded_parts(tmp_path):
    preset = tmp_path / "plane.json"
    preset.write_text(json.dumps({"format": "sdf-preview-preset", "version": 1, "name": "Plane",
                                  "objects": [{"name": "Ground", "kind": "plane", "params": {}}]}))
    code, err, before, after = _run(tmp_path, "--preset", preset, "--resolution", "16", "--out", tmp_path / "x.vdb")
    assert code == 2 and "unbounded" in err
    assert before == after


def test_an_unbounded_plane_is_clipped_into_a_closed_slab(renderer):
    scene = Scene(name="ground", objects=(make_node("Ground", "plane", {}),
                                          make_node("Ball", "sphere", {"radius": 0.5}, location=(0, 0, 0.8))))
    bake = bake_mesh(scene, 32, renderer)
    assert bake.grid.clip is not None
    assert meshing.boundary_edge_count(bake.mesh.faces) == 0
    lo, hi = bake.grid.clip
    assert (bake.mesh.vertices >= lo - 1e-6).all() and (bake.mesh.vertices <= hi + 1e-6).all()


def test_mesh_command_writes_a_coloured_ply(tmp_path):
    from tests.helpers import run_main
    code, out, err = run_main("mesh", "--preset", "primitives", "--resolution", "24", "--out", tmp_path / "p.ply")
    assert code == 0, err
    back = meshfile.read_ply(tmp_path / "p.ply")
    assert len(back.faces) > 100 and meshing.boundary_edge_count(back.faces) == 0
    assert len(np.unique(back.colors, axis=0)) > 3          # the presets' materials, not one colour


@pytest.mark.parametrize("offset", [0.0, 0.5])
def test_half_voxel_shift_finds_blender_42s_offset(offset):
    """Volume to Mesh in Blender 4.2 and 4.5 puts its vertices half a voxel up every axis (5.0 does not):
    the shift that puts them back is found from the field alone, and is 0 where there is none."""
    voxel = 0.03
    rng = np.random.default_rng(4)
    n = rng.normal(size=(3000, 3))
    on = CENTRE + SPHERE_R * n / np.linalg.norm(n, axis=1, keepdims=True)
    on += rng.normal(scale=0.01 * voxel, size=on.shape)                # marching cubes' own error
    shift = meshing.half_voxel_shift(on + offset * voxel, sphere_sdf, voxel)
    assert np.array_equal(shift, np.full(3, -offset * voxel))
    slab = np.concatenate([on[:, :2], np.full((len(on), 1), 0.5)], axis=1) + offset * voxel
    # normals all along z: x and y are not constrained and stay 0
    assert np.array_equal(meshing.half_voxel_shift(slab, lambda p: p[:, 2] - 0.5, voxel)[:2], [0.0, 0.0])
