"""Sampled distance grids (issue 26): a level set as a dense block of distances at the nodes of a
regular grid, read from an OpenVDB file or built from a triangle mesh by OpenVDB's mesh to level
set, and sampled as the tracer will sample it (trilinear inside the grid's box, a bound outside).

The field of a grid is a bound on the distance everywhere:
- inside the box of its nodes, the trilinear interpolation of the stored distances (each clamped
  to the narrow band's half width, as a level set stores them). The distances are 1-Lipschitz, so
  each partial derivative of the interpolant is at most 1 and its gradient at most sqrt(3):
  LIPSCHITZ, the step factor the tracer takes.
- outside it, max(distance to the box, sample at the nearest point of the box - the distance to
  that point): the surface lies inside the box, and the sample less the way to it is a lower bound
  by the same Lipschitz bound of the distance itself.

This module holds the grid and its numpy sampler (the reference the GLSL mirrors); no bpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import SDFError

LIPSCHITZ = math.sqrt(3.0)
MAX_NODES = 256 ** 3          # a grid's dense block at most (64 MiB of float32)


@dataclass(frozen=True)
class DistanceGrid:
    """Distances at nodes origin + voxel * (i, j, k); `band` bounds their magnitude."""
    values: np.ndarray            # (ni, nj, nk) float32
    origin: np.ndarray            # (3,) float64, the node (0, 0, 0)
    voxel: float
    band: float

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(s) for s in self.values.shape)

    @property
    def lo(self) -> np.ndarray:
        return self.origin

    @property
    def hi(self) -> np.ndarray:
        return self.origin + (np.array(self.shape) - 1) * self.voxel

    def sample(self, points: np.ndarray) -> np.ndarray:
        """The grid's field at (N, 3) points (float64): trilinear inside the box, a bound outside."""
        p = np.asarray(points, dtype=np.float64)
        c = np.clip(p, self.lo, self.hi)
        away = np.linalg.norm(p - c, axis=1)
        inside = self._trilinear(c)
        return np.where(away > 0.0, np.maximum(away, inside - away), inside)

    def _trilinear(self, c: np.ndarray) -> np.ndarray:
        g = (c - self.origin) / self.voxel
        n = np.array(self.shape)
        i0 = np.clip(np.floor(g).astype(np.int64), 0, n - 2)
        f = np.clip(g - i0, 0.0, 1.0)
        v = self.values
        out = np.zeros(len(c))
        for dx in (0, 1):
            wx = f[:, 0] if dx else 1.0 - f[:, 0]
            for dy in (0, 1):
                wy = f[:, 1] if dy else 1.0 - f[:, 1]
                for dz in (0, 1):
                    wz = f[:, 2] if dz else 1.0 - f[:, 2]
                    out += wx * wy * wz * v[i0[:, 0] + dx, i0[:, 1] + dy, i0[:, 2] + dz]
        return out


def _check_size(shape, where: str) -> None:
    n = int(np.prod(shape))
    if n > MAX_NODES:
        raise SDFError(f"{where}: the grid's block is {shape[0]}x{shape[1]}x{shape[2]} nodes, more than "
                       f"{round(MAX_NODES ** (1 / 3))}^3; use a coarser grid (a larger voxel)")


def from_vdb_grid(grid, where: str) -> DistanceGrid:
    """A dense DistanceGrid of an OpenVDB float level set (its active box plus a node of background
    on every side, so the interpolation sees the band's edge)."""
    vdb_class = str(getattr(grid, "gridClass", ""))
    if getattr(grid, "valueTypeName", "float") not in ("float", "double"):
        raise SDFError(f"{where}: grid '{grid.name}' holds {grid.valueTypeName} values; a level set holds floats")
    if "FOG" in vdb_class.upper():
        raise SDFError(f"{where}: grid '{grid.name}' is a fog volume (densities), not a level set (distances)")
    (i0, j0, k0), (i1, j1, k1) = grid.evalActiveVoxelBoundingBox()
    if i1 < i0:
        raise SDFError(f"{where}: grid '{grid.name}' has no active voxels")
    lo = np.array([i0, j0, k0]) - 1
    shape = tuple(int(v) for v in np.array([i1, j1, k1]) + 2 - lo)
    _check_size(shape, where)
    xf = grid.transform
    h = xf.voxelSize()
    if not (abs(h[0] - h[1]) <= 1e-6 * h[0] and abs(h[0] - h[2]) <= 1e-6 * h[0]):
        raise SDFError(f"{where}: grid '{grid.name}' has voxels of {h[0]:g} x {h[1]:g} x {h[2]:g}; "
                       f"resample it to cubic voxels")
    o = np.array(xf.indexToWorld(tuple(float(v) for v in lo)))
    step = np.array(xf.indexToWorld(tuple(float(v) for v in lo + (1, 0, 0)))) - o
    if np.abs(step - (h[0], 0.0, 0.0)).max() > 1e-6 * h[0]:
        raise SDFError(f"{where}: grid '{grid.name}' is rotated in its file; bake it axis-aligned "
                       f"(rotate the node instead)")
    bg = float(grid.background)
    values = np.full(shape, bg, dtype=np.float32)
    grid.copyToArray(values, ijk=tuple(int(v) for v in lo))
    values = np.clip(values, -abs(bg), abs(bg)).astype(np.float32)
    return DistanceGrid(values, o.astype(np.float64), float(h[0]), abs(bg))


def read_level_set(path, grid_name: str = "surface") -> DistanceGrid:
    """The float level set `grid_name` of a .vdb file (the add-on's bake, Blender's volumes, any
    OpenVDB tool) as a DistanceGrid; one clear error for a missing file, grid or a grid of another
    kind."""
    from .vdb import openvdb
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise SDFError(f"{where}: no such file (a vdb node reads a .vdb level set)")
    vdb = openvdb()
    try:
        names = [m.name for m in vdb.readAllGridMetadata(str(path))]
    except Exception as e:                         # (OpenVDB raises its own types for a damaged file)
        raise SDFError(f"{where}: not a readable OpenVDB file ({str(e).splitlines()[0] if str(e) else e})") from None
    if grid_name not in names:
        raise SDFError(f"{where}: no grid '{grid_name}' (it holds {', '.join(repr(n) for n in names) or 'none'})")
    return from_vdb_grid(vdb.read(str(path), grid_name), f"{where}: grid '{grid_name}'")


def from_mesh(vertices: np.ndarray, triangles: np.ndarray, resolution: int, half_width: float = 3.0,
              where: str = "mesh") -> DistanceGrid:
    """A closed triangle mesh as a DistanceGrid, `resolution` voxels along its longest side, by
    OpenVDB's mesh to level set (its sign tolerates self-intersections and degenerate faces)."""
    from .vdb import openvdb
    v = np.asarray(vertices, dtype=np.float32).reshape(-1, 3)
    t = np.asarray(triangles, dtype=np.uint32).reshape(-1, 3)
    if not len(v) or not len(t):
        raise SDFError(f"{where}: the mesh has no faces")
    ext = float(np.max(v.max(axis=0) - v.min(axis=0)))
    if not ext > 0.0:
        raise SDFError(f"{where}: the mesh is a single point")
    vdb = openvdb()
    h = ext / max(int(resolution), 2)
    grid = vdb.FloatGrid.createLevelSetFromPolygons(v, triangles=t, transform=vdb.createLinearTransform(h),
                                                      halfWidth=float(half_width))
    return from_vdb_grid(grid, where)
