"""The mesher's numpy half (core/meshing.py) against the numpy reference, with no GL: the narrow
band, marching cubes and the projection onto the surface of a smooth union of a sphere and a box
and of a plain sphere: closed, on the reference's zero set, the sphere's volume."""
from __future__ import annotations

import math

import numpy as np
import pytest

from addon.core import meshing, reference
from addon.core.flatten import flatten
from addon.core.scene import Scene, make_node

pytest.importorskip("skimage", reason="missing: scikit-image (make venv installs it)")


def _mesh(scene, resolution):
    flat = flatten(scene)

    def field(p):
        return reference.evaluate(flat, p)
    grid = meshing.grid_for(scene, resolution)
    band = meshing.sample_band(grid, field)
    verts, faces = meshing.marching_cubes(band)
    projected, residual, _normals = meshing.project(verts, field, grid.voxel)
    return grid, verts, projected, residual, faces, field


def test_a_sphere_meshes_closed_on_its_surface_with_its_volume():
    scene = Scene(objects=(make_node("ball", "sphere", {"radius": 0.7}, location=(0.1, -0.2, 0.3)),))
    grid, verts, projected, residual, faces, field = _mesh(scene, 48)
    assert len(faces) > 1000 and meshing.boundary_edge_count(faces) == 0
    r = np.linalg.norm(projected - (0.1, -0.2, 0.3), axis=1)
    assert np.abs(r - 0.7).max() < 1e-3 * grid.voxel           # projected onto the reference's surface
    assert np.abs(np.linalg.norm(verts - (0.1, -0.2, 0.3), axis=1) - 0.7).max() < 0.5 * grid.voxel
    volume = meshing.mesh_volume(projected, faces)
    assert volume == pytest.approx(4.0 / 3.0 * math.pi * 0.7 ** 3, rel=5e-3)


def test_a_smooth_union_meshes_closed_on_the_references_zero_set():
    blend = make_node("blend", "smooth_union", {"k": 0.25}, children=[
        make_node("ball", "sphere", {"radius": 0.6}),
        make_node("block", "box", {"size": (0.8, 0.8, 0.8)}, location=(0.6, 0.0, 0.2), rotation_euler=(0.3, 0.2, 0.0))])
    grid, _verts, projected, residual, faces, field = _mesh(Scene(objects=(blend,)), 40)
    assert meshing.boundary_edge_count(faces) == 0
    assert np.percentile(np.abs(field(projected)), 99) < 1e-3 * grid.voxel
    assert np.abs(field(projected)).max() < 0.05 * grid.voxel      # (a box's edges: the worst of the projection)
    assert np.allclose(np.abs(field(projected)), residual, atol=1e-9)
