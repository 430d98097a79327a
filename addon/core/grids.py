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
from .held import MEMORY, Bounded, file_version, memory_label, memory_name

LIPSCHITZ = math.sqrt(3.0)
MAX_NODES = 272 ** 3          # a grid's dense block at most (80 MiB of float32): 256 voxels and its band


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
    bg = abs(float(grid.background))
    values = np.full(shape, bg, dtype=np.float32)
    grid.copyToArray(values, ijk=tuple(int(v) for v in lo))
    values = beyond_the_band(np.clip(values, -bg, bg), bg, float(h[0]))
    return DistanceGrid(values, o.astype(np.float64), float(h[0]), bg)


def beyond_the_band(values: np.ndarray, band: float, voxel: float) -> np.ndarray:
    """A level set's nodes beyond its narrow band hold only the band's half width; give them a lower
    bound on their distance instead: a path from such a node to the surface crosses the band's edge,
    so its distance is at least the half width plus its distance to the nearest node in the band
    (less a voxel, for the nodes' spacing). Soft shadows, occlusion and wide blends then read a
    distance, not a plateau (a plateau cast a square penumbra around a grid's box)."""
    from .mathutil import distance_transform as distance_transform_edt   # (SciPy's where installed)
    inband = np.abs(values) < band * (1.0 - 1e-6)
    if not inband.any() or inband.all():
        return values.astype(np.float32)
    far = ~inband
    edt = distance_transform_edt(far)            # voxels to the nearest node in the band
    out = values.astype(np.float64)
    out[far] = np.sign(values[far]) * (band + np.maximum(edt[far] - 1.0, 0.0) * voxel)
    return out.astype(np.float32)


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
              where: str = "mesh", shell: float = 0.0, builder: str | None = None) -> DistanceGrid:
    """A triangle mesh as a DistanceGrid, `resolution` voxels along its longest side, a band of
    `half_width` voxels. Its inside is the six-ray winding vote of core/meshsdf.py (a closed mesh
    with small holes or self-intersections keeps it); an open mesh, which encloses nothing, is a
    shell `shell` thick (two voxels where 0). The unsigned distances come from OpenVDB's mesh to
    level set where its Python module is (12x faster at 96 voxels: docs/grid_costs.md), from the numpy builder
    otherwise (Blender 4.2's Python has no OpenVDB); `builder` ("openvdb", "numpy") forces one."""
    from . import meshsdf
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    use = builder or ("openvdb" if openvdb_available() else "numpy")
    magnitude = None
    if use == "openvdb":
        def magnitude(origin, voxel, shape, half):
            return openvdb_unsigned(v, t, origin, voxel, shape, half)
    elif use != "numpy":
        raise ValueError(f"unknown mesh builder {use!r}")
    ext = float(np.max(v.max(axis=0) - v.min(axis=0))) if len(v) else 0.0
    voxel = ext / max(int(resolution), 2) if ext > 0 else 1.0

    def build(half: float):
        if ext > 0:
            _check_size(tuple(int(x) for x in np.ceil((v.max(axis=0) - v.min(axis=0)) / voxel) + 2 * np.ceil(half)
                              + 3), where)
        return meshsdf.mesh_distance(v, t, resolution, half, where, magnitude)
    values, origin, voxel, band, enclosed = build(float(half_width))
    if not enclosed:                                     # open: a shell around the surface
        shell = float(shell) if shell > 0 else 2.0 * voxel
        values, origin, voxel, band, _ = build(float(half_width) + 0.5 * shell / voxel)
        band = band - 0.5 * shell
        values = np.minimum(values - 0.5 * shell, band)
    values = beyond_the_band(values.astype(np.float32), band, voxel)
    return DistanceGrid(values, origin.astype(np.float64), float(voxel), float(band))


def openvdb_available() -> bool:
    from .vdb import openvdb
    try:
        openvdb()
    except SDFError:
        return False
    return True


def openvdb_unsigned(v, t, origin, voxel, shape, half) -> np.ndarray:
    """OpenVDB's mesh to level set on the grid (origin, voxel, shape): |values| (its sign, from a
    flood fill of the outside, is not used: one hole lets the flood in)."""
    from .vdb import openvdb
    vdb = openvdb()
    matrix = [[voxel, 0, 0, 0], [0, voxel, 0, 0], [0, 0, voxel, 0],
              [float(origin[0]), float(origin[1]), float(origin[2]), 1.0]]
    xf = vdb.createLinearTransform(matrix)
    grid = vdb.FloatGrid.createLevelSetFromPolygons(v.astype(np.float32), triangles=t.astype(np.uint32),
                                                      transform=xf, halfWidth=float(half))
    out = np.full(shape, float(half) * voxel, dtype=np.float32)
    grid.copyToArray(out, ijk=(0, 0, 0))
    return np.abs(out)


# ---- files, cached ---------------------------------------------------------------------------

MAX_CACHED = 16
_CACHE = Bounded(MAX_CACHED)        # (kind, file version or memory name, ...) -> DistanceGrid


def _cached(key, make) -> DistanceGrid:
    return _CACHE.get_or_make(key, make)


def vdb_grid(file: str, grid: str = "surface") -> DistanceGrid:
    """A vdb node's grid (read once per file version)."""
    path = Path(file)
    if not path.is_file():
        raise SDFError(f"{path}: no such file (a vdb node reads a .vdb level set)")
    return _cached(("vdb", file_version(path), grid), lambda: read_level_set(path, grid))


MAX_HALF_WIDTH = 32          # voxels: the widest band a blend radius may ask of a mesh's grid


_MEMORY = Bounded(4 * MAX_CACHED)   # memory name -> (vertices, triangles): Blender objects' meshes


def remember_mesh(label: str, vertices: np.ndarray, triangles: np.ndarray) -> str:
    """A mesh held in memory (Blender's evaluated mesh of an object) under a name for a mesh node's
    `file`: `memory:LABEL:HASH`, the hash of its data, so that an edit of the mesh is a new name
    (a new grid) and the same mesh is the same name (the same grid)."""
    v = np.ascontiguousarray(vertices, dtype=np.float64).reshape(-1, 3)
    t = np.ascontiguousarray(triangles, dtype=np.int64).reshape(-1, 3)
    key = memory_name(label, v.tobytes() + t.tobytes())
    if key not in _MEMORY:
        _MEMORY.put(key, (v, t))
    return key


def remembered_mesh(file: str):
    """The mesh a `memory:` name holds, or None."""
    return _MEMORY.get(file)


def mesh_grid(file: str, resolution: int, reach: float = 0.0, shell: float = 0.0) -> DistanceGrid:
    """A mesh node's grid from a PLY or OBJ file, or a mesh held in memory (remember_mesh), built once
    per file version, resolution and band: its band reaches `reach` (the widest blend or rounding
    above it) beyond the surface, and at least 3 voxels."""
    if file.startswith(MEMORY):
        held = _MEMORY.get(file)
        if held is None:
            raise SDFError(f"mesh '{memory_label(file)}': its geometry is not in memory any more; read the "
                           f"scene again")
        v, f = held
        key = ("memory", file)
    else:
        path = Path(file)
        if not path.is_file():
            raise SDFError(f"{path}: no such file (a mesh node reads a .ply or .obj mesh)")
        v, f = _cached_mesh(path)
        key = ("mesh", file_version(path))
    if not np.isfinite(v).all():
        raise SDFError(f"{file}: the mesh has vertices that are not finite numbers")
    ext = float(np.max(v.max(axis=0) - v.min(axis=0))) if len(v) else 1.0
    voxel = ext / max(int(resolution), 2)
    half = int(min(MAX_HALF_WIDTH, max(3, math.ceil(reach / max(voxel, 1e-12)) + 2)))

    def make():
        return from_mesh(v, f, resolution, half_width=float(half), where=file, shell=shell)
    full = (*key, int(resolution), half, float(shell))
    if key[0] == "memory":
        label = (memory_label(file), int(resolution), half, float(shell))
        return _BACKGROUND.grid(full, label, make)
    return _cached(full, make)


class _BackgroundBuilds:
    """Grids of edited meshes built on a thread of their own while the last grid of the same mesh
    stays in use (the live preview turns it on: a drag elsewhere keeps its frame rate while a
    256-voxel rock rebuilds for seconds). ready() names the meshes whose grid was built, for the
    main thread to read their nodes again; a finished grid is taken in by publish(), which the GL
    thread calls before it reads a scene, so one frame never mixes two grids of a mesh (the nodes
    then get the new grid, and nothing compiles).
    Off (the command line, tests, bakes): every grid is built when it is asked for."""

    def __init__(self):
        import threading
        self.enabled = False
        self._lock = threading.Lock()
        self._latest: dict[tuple, tuple] = {}     # (mesh name, resolution, band, shell) -> (key, grid)
        self._building: dict[tuple, object] = {}  # key -> Future
        self._finished: list[tuple] = []          # (key, label, grid or exception) not yet published
        self._ready: set[str] = set()             # mesh names whose new grid was published
        self._pool = None

    def grid(self, key: tuple, label: tuple, make) -> DistanceGrid:
        g = _CACHE.get(key)
        if g is not None:
            self._latest[label] = (key, g)
            return g
        last = self._latest.get(label)
        if not self.enabled or last is None:
            g = _cached(key, make)                 # a first grid: nothing to show meanwhile
            self._latest[label] = (key, g)
            return g
        with self._lock:
            failed = [x for x in self._finished if x[0] == key and isinstance(x[2], BaseException)]
            if failed:
                self._finished.remove(failed[0])
                raise failed[0][2]
            if key not in self._building:
                if self._pool is None:
                    from concurrent.futures import ThreadPoolExecutor
                    self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="sdf-grid")
                self._building[key] = self._pool.submit(self._build, key, label, make)
        return last[1]                              # the last grid stays until the new one is in

    def _build(self, key, label, make):
        try:
            result = make()
        except BaseException as e:                 # (reported where the grid is next asked for)
            result = e
        with self._lock:
            self._building.pop(key, None)
            self._finished.append((key, label, result))
            self._ready.add(label[0])

    def publish(self) -> int:
        """Take in the grids finished since the last call; how many."""
        with self._lock:
            done = [x for x in self._finished if not isinstance(x[2], BaseException)]
            self._finished = [x for x in self._finished if isinstance(x[2], BaseException)]
        for key, label, g in done:
            self._latest[label] = (key, _CACHE.put(key, g))
        return len(done)

    def ready(self) -> set[str]:
        """The meshes (by name) whose new grid was built (or failed) since the last call: read their
        nodes again; the frame that does publishes the grid first."""
        with self._lock:
            out, self._ready = self._ready, set()
        return out

    def busy(self) -> bool:
        with self._lock:
            return bool(self._building)

    def wait(self, timeout: float = 600.0) -> None:
        """Until every build under way has finished (tests, and stopping the preview)."""
        import time
        deadline = time.monotonic() + timeout
        while self.busy() and time.monotonic() < deadline:
            time.sleep(0.005)


_BACKGROUND = _BackgroundBuilds()


def background_builds(on: bool) -> None:
    """Build the grids of edited meshes in the background (the live preview), or when asked (off)."""
    _BACKGROUND.enabled = bool(on)       # (off: a build under way finishes and comes in at the next
                                         # publish; a grid asked for before then is built on the spot)


def publish_grids() -> int:
    """The GL thread, before it reads a scene: take in the grids built in the background."""
    return _BACKGROUND.publish()


def grids_ready() -> set[str]:
    """The names of the meshes whose new grid was built since the last call (read their nodes again)."""
    return _BACKGROUND.ready()


_MESHES = Bounded(MAX_CACHED)       # file version -> (vertices, triangles)


def _cached_mesh(path: Path):
    from .meshfile import read_mesh
    return _MESHES.get_or_make(file_version(path), lambda: read_mesh(path))


# ---- the scene's atlas: every grid in one 3D texture --------------------------------------------

@dataclass(frozen=True)
class Atlas:
    """The distinct grids of a scene side by side along Z (one node of gap between them), as one
    3D texture the shaders sample: `offsets[i]` is grid i's first texel."""
    grids: tuple[DistanceGrid, ...]
    offsets: tuple[tuple[int, int, int], ...]
    size: tuple[int, int, int]                   # (x, y, z) texels

    @staticmethod
    def plan(grids) -> "Atlas":
        grids = tuple(grids)
        x = max((g.shape[0] for g in grids), default=1)
        y = max((g.shape[1] for g in grids), default=1)
        offsets, z = [], 0
        for g in grids:
            offsets.append((0, 0, z))
            z += g.shape[2] + 1
        return Atlas(grids, tuple(offsets), (x, y, max(z, 1)))

    def texels(self) -> np.ndarray:
        """(z, y, x) float32, as a 3D texture's data (x fastest)."""
        out = np.zeros(self.size[::-1], dtype=np.float32)
        for g, (ox, oy, oz) in zip(self.grids, self.offsets):
            ni, nj, nk = g.shape
            out[oz:oz + nk, oy:oy + nj, ox:ox + ni] = g.values.transpose(2, 1, 0)
        return out

    @property
    def key(self) -> tuple:
        return tuple(id(g) for g in self.grids)


def derived_values(g: DistanceGrid, offset=(0, 0, 0)) -> dict:
    """A sampled node's derived values (catalog's derived): its grid's first node, node counts,
    place in the atlas and voxel."""
    return {"grid_origin": tuple(float(v) for v in g.origin), "grid_nodes": tuple(float(v) for v in g.shape),
            "grid_atlas": tuple(float(v) for v in offset), "grid_voxel": float(g.voxel)}
