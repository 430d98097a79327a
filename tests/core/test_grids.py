"""Sampled distance grids (issue 26, groundwork): a level set read from a .vdb and one built from a
triangle mesh, sampled as the tracer will sample them: the distance within half a voxel over the
band, a bound outside the grid's box, one clear error for a missing file or grid."""
from __future__ import annotations

import numpy as np
import pytest

from addon.core import grids
from addon.core.errors import SDFError



def _openvdb_or_skip():
    from addon.core.vdb import openvdb
    try:
        return openvdb()
    except SDFError as e:
        pytest.skip(f"missing: {e}")


def _ico_sphere(radius=1.0, subdivisions=4):
    from addon.studies.sample_assets import ico_sphere
    return ico_sphere(radius, subdivisions)


def _near_surface(r, n=4000, spread=0.12, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d * (r + rng.uniform(-spread, spread, (n, 1)))


def test_a_mesh_sphere_is_the_spheres_distance_within_half_a_voxel():
    v, f = _ico_sphere(1.0)
    g = grids.from_mesh(v, f, resolution=64)
    assert g.voxel == pytest.approx(2.0 / 64, rel=1e-3)
    pts = _near_surface(1.0, spread=2 * g.voxel)
    err = np.abs(g.sample(pts) - (np.linalg.norm(pts, axis=1) - 1.0))
    assert err.max() < 0.5 * g.voxel
    assert g.sample(np.zeros((1, 3)))[0] < 0 and g.sample(np.array([[0.0, 0.0, 1.5]]))[0] > 0


def test_outside_its_box_the_grid_is_a_bound_on_the_distance():
    v, f = _ico_sphere(1.0)
    g = grids.from_mesh(v, f, resolution=32)
    rng = np.random.default_rng(3)
    far = rng.normal(size=(2000, 3))
    far = far / np.linalg.norm(far, axis=1, keepdims=True) * rng.uniform(1.3, 20.0, (2000, 1))
    true = np.linalg.norm(far, axis=1) - 1.0
    got = g.sample(far)
    assert (got <= true + 0.5 * g.voxel).all() and (got > 0).all()
    box = np.linalg.norm(far - np.clip(far, g.lo, g.hi), axis=1)
    assert (got >= box - 1e-9).all()


def test_a_baked_vdb_reads_back_as_the_same_surface(tmp_path, renderer):
    """The round trip: the add-on's own bake of a sphere, read as a level set, within a voxel."""
    _openvdb_or_skip()
    from addon.core import vdb as vdbfile
    from addon.core.scene import Scene, make_node
    from addon.gpu.sampling import bake_volume
    scene = Scene(objects=(make_node("ball", "sphere", {"radius": 0.8}, location=(0.1, 0.2, 0.3)),))
    bake = bake_volume(scene, 48, renderer)
    path = vdbfile.write_vdb(tmp_path / "ball.vdb", bake.band, bake.band_colours)
    g = grids.read_level_set(path, "surface")
    assert g.voxel == pytest.approx(bake.grid.voxel)
    pts = _near_surface(0.8, spread=2 * g.voxel) + (0.1, 0.2, 0.3)
    err = np.abs(g.sample(pts) - (np.linalg.norm(pts - (0.1, 0.2, 0.3), axis=1) - 0.8))
    assert err.max() < g.voxel


def test_a_missing_file_or_grid_is_one_clear_error(tmp_path):
    _openvdb_or_skip()
    with pytest.raises(SDFError, match="no such file"):
        grids.read_level_set(tmp_path / "none.vdb")
    from addon.core import vdb as vdbfile
    vdb = vdbfile.openvdb()
    g = vdb.FloatGrid(0.1)
    g.name = "density"
    vdb.write(str(tmp_path / "d.vdb"), grids=[g])
    with pytest.raises(SDFError, match="no grid 'surface' \\(it holds 'density'\\)"):
        grids.read_level_set(tmp_path / "d.vdb")
    (tmp_path / "junk.vdb").write_bytes(b"not a vdb")
    with pytest.raises(SDFError, match="not a readable OpenVDB file"):
        grids.read_level_set(tmp_path / "junk.vdb")


def test_without_scipy_the_distance_transform_is_still_a_lower_bound(monkeypatch):
    """Blender's Python has no SciPy (the extension bundles none): the numpy fallback, the city-block
    distance over sqrt(3), never exceeds the exact Euclidean one (the cells' floor and a grid's
    nodes beyond its band rely on it being a lower bound)."""
    import builtins
    from scipy.ndimage import distance_transform_edt
    from addon.core.mathutil import distance_transform
    rng = np.random.default_rng(2)
    mask = rng.uniform(size=(30, 20, 25)) > 0.02
    exact = distance_transform_edt(mask)
    real_import = builtins.__import__

    def no_scipy(name, *a, **kw):
        if name.startswith("scipy"):
            raise ImportError(name)
        return real_import(name, *a, **kw)
    monkeypatch.setattr(builtins, "__import__", no_scipy)
    fallback = distance_transform(mask)
    assert (fallback <= exact + 1e-9).all() and (fallback[~mask] == 0).all()
    assert fallback[mask].mean() > 0.5 * exact[mask].mean()
