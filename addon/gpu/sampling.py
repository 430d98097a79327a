"""Baking on the GPU: the generated map() and mapMat() evaluated in batches for the narrow band,
the projection and the vertex colours (core/meshing.py does the rest), timed apart."""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..core import meshfile, meshing
from ..core.meshing import BRICK, Band, BakeCancelled, BakeError, Grid, Mesh
from ..core.scene import Scene

BATCH = 1 << 20          # points per draw (a 1024 x 1024 target)


@dataclass
class FieldSampler:
    """The scene's field at world points through one renderer; counts evaluations and time."""
    renderer: object
    scene: Scene
    grid: Grid | None = None
    evaluations: int = 0
    seconds: float = 0.0
    cancelled: Callable[[], bool] = lambda: False

    def _run(self, points: np.ndarray, variant: str) -> np.ndarray:
        pts = np.asarray(points, np.float64).reshape(-1, 3)
        out = []
        t0 = time.perf_counter()
        for s in range(0, len(pts), BATCH):
            if self.cancelled():
                raise BakeCancelled("bake cancelled, nothing written")
            out.append(self.renderer.evaluate(self.scene, pts[s:s + BATCH], variant))
        self.seconds += time.perf_counter() - t0
        self.evaluations += len(pts)
        if not out:
            return np.zeros((0, 4) if variant == "mapMat" else 0, np.float32)
        return np.concatenate(out)

    def distance(self, points) -> np.ndarray:
        d = self._run(points, "map").astype(np.float64)
        return self.grid.clip_field(points, d) if self.grid is not None else d

    def material(self, points) -> np.ndarray:
        """(N, 4): the unclipped distance, then mapMat's colour."""
        return self._run(points, "mapMat").astype(np.float64)

    def colour(self, points) -> np.ndarray:
        return self.material(points)[:, 1:4]


@dataclass
class Bake:
    grid: Grid
    band: Band
    mesh: Mesh | None = None
    band_colours: np.ndarray | None = None
    stats: dict = field(default_factory=dict)


def sample(scene: Scene, resolution: int, renderer=None, progress=lambda f: None,
           cancelled=lambda: False) -> tuple[Grid, Band, FieldSampler]:
    from .renderer import Renderer
    grid = meshing.grid_for(scene, resolution)
    sampler = FieldSampler(renderer or Renderer(), scene, grid, cancelled=cancelled)
    band = meshing.sample_band(grid, sampler.distance, progress, cancelled)
    return grid, band, sampler


def bake_mesh(scene: Scene, resolution: int, renderer=None, progress=lambda f: None,
              cancelled=lambda: False, sharp: bool = True) -> Bake:
    """Field -> narrow band -> marching cubes -> projection -> sharp features -> colours."""
    t0 = time.perf_counter()
    grid, band, sampler = sample(scene, resolution, renderer, progress, cancelled)
    t_band = time.perf_counter()
    verts, faces = meshing.marching_cubes(band, progress, cancelled)
    if not len(faces):
        raise BakeError(f"scene '{scene.name}': no surface at {resolution} voxels across (is everything "
                        f"smaller than a voxel?)")
    t_mc = time.perf_counter()
    mesh = onto_surface(sampler, grid, verts, faces, progress, sharp)
    t1 = time.perf_counter()
    mesh.stats.update({"bricks": int(len(band.bricks)), "bricks_total": int(np.prod(grid.bricks)),
                       "evaluations": sampler.evaluations, "band_evaluations": band.evaluations,
                       "field_s": sampler.seconds, "band_s": t_band - t0, "marching_cubes_s": t_mc - t_band,
                       "total_s": t1 - t0})
    return Bake(grid, band, mesh, None, mesh.stats)


def onto_surface(sampler: FieldSampler, grid: Grid, verts: np.ndarray, faces: np.ndarray,
                 progress=lambda f: None, sharp: bool = True) -> Mesh:
    """Any mesh of the field's surface (marching cubes' here, Blender's Volume to Mesh in the
    add-on): vertices projected onto the surface, sharp features back, mapMat's colour there.
    `faces` are triangles (they give sharpen its vertex rings); they come back unchanged."""
    verts, _dist, normals = meshing.project(np.asarray(verts, np.float64), sampler.distance, grid.voxel)
    progress(0.9)
    moved = 0
    if sharp:
        verts, moved = meshing.sharpen(verts, normals, faces, sampler.distance, grid.voxel)
    mat = sampler.material(verts)
    dist = np.abs(grid.clip_field(verts, mat[:, 0]))
    progress(1.0)
    stats = {"resolution": grid.resolution, "voxel": grid.voxel, "grid": list(grid.shape),
             "vertices": int(len(verts)), "faces": int(len(faces)), "sharpened": moved,
             "max_distance_voxels": float(dist.max() / grid.voxel) if len(dist) else 0.0,
             "clipped": grid.clip is not None}
    return Mesh(verts, faces, np.clip(mat[:, 1:4], 0.0, None), grid.voxel, stats)


def surface_mesh(scene: Scene, grid: Grid, verts: np.ndarray, faces: np.ndarray, renderer=None,
                 progress=lambda f: None, cancelled=lambda: False, sharp: bool = True,
                 snap_half_voxel: bool = False) -> Mesh:
    """onto_surface through a renderer of its own (the GL thread's, or a new one); with
    `snap_half_voxel`, a mesh put half a voxel off the grid's nodes (meshing.half_voxel_shift) is
    moved back first."""
    from .renderer import Renderer
    sampler = FieldSampler(renderer or Renderer(), scene, grid, cancelled=cancelled)
    t0 = time.perf_counter()
    shift = np.zeros(3)
    if snap_half_voxel:
        shift = meshing.half_voxel_shift(np.asarray(verts, np.float64), sampler.distance, grid.voxel)
        verts = np.asarray(verts, np.float64) + shift
    mesh = onto_surface(sampler, grid, verts, faces, progress, sharp)
    mesh.stats.update({"evaluations": sampler.evaluations, "field_s": sampler.seconds,
                       "surface_s": time.perf_counter() - t0, "shift_voxels": (shift / grid.voxel).tolist()})
    return mesh


def bake_volume(scene: Scene, resolution: int, renderer=None, progress=lambda f: None,
                cancelled=lambda: False) -> Bake:
    """Field -> narrow band, with mapMat's colour at the band's nodes (for the Cd grid)."""
    t0 = time.perf_counter()
    grid, band, sampler = sample(scene, resolution, renderer, progress, cancelled)
    local = np.stack(np.meshgrid(*[np.arange(BRICK)] * 3, indexing="ij"), -1).reshape(-1, 3)
    colours = np.zeros(band.values.shape + (3,), np.float32)
    flat_vals = band.values.reshape(len(band.bricks), -1)
    inband = np.abs(flat_vals) < grid.band
    b_idx, n_idx = np.nonzero(inband)
    pts = grid.points(band.bricks[b_idx] * BRICK + local[n_idx])
    c = sampler.colour(pts) if len(pts) else np.zeros((0, 3))
    colours.reshape(len(band.bricks), -1, 3)[b_idx, n_idx] = c
    progress(1.0)
    stats = {"resolution": resolution, "voxel": grid.voxel, "grid": list(grid.shape),
             "bricks": int(len(band.bricks)), "active_voxels": int(len(pts)),
             "evaluations": sampler.evaluations, "field_s": sampler.seconds, "total_s": time.perf_counter() - t0,
             "clipped": grid.clip is not None}
    return Bake(grid, band, None, colours, stats)


def bake_to_file(scene: Scene, resolution: int, out, renderer=None, progress=lambda f: None,
                 cancelled=lambda: False) -> Bake:
    """The `mesh` command's work: .ply / .obj (coloured mesh) or .vdb (level set + Cd)."""
    from ..core import vdb
    out = Path(out)
    ext = out.suffix.lower()
    if ext not in meshfile.MESH_FORMATS + (".vdb",):
        raise BakeError(f"{out}: unsupported format '{out.suffix}'; use .ply, .obj or .vdb")
    if ext == ".vdb":
        vdb.openvdb()                      # before the work: a missing module is one line now
        bake = bake_volume(scene, resolution, renderer, progress, cancelled)
        t = time.perf_counter()
        vdb.write_vdb(out, bake.band, bake.band_colours)
    else:
        bake = bake_mesh(scene, resolution, renderer, progress, cancelled)
        t = time.perf_counter()
        meshfile.write_mesh(out, bake.mesh)
    bake.stats["write_s"] = time.perf_counter() - t
    return bake
