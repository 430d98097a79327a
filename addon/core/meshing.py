"""Baking the field into geometry, the numpy half: the grid, the narrow band, marching cubes,
projection onto the surface, sharp features, and mesh files (PLY, OBJ).

The field comes in as a function of (N, 3) world points (the GPU's map() in use, the numpy
reference in tests), so nothing here knows about GL. The grid's extent is the scene's bounds; a
scene with an unbounded part (a ground plane, an endless repetition) is baked as its field
intersected with the box around its bounded parts plus a margin, so the plane becomes a slab
and the mesh is still closed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .bounds import Aabb, transform_aabb, union_bounds
from .errors import SDFError
from .flatten import FlatNode, flatten
from .scene import Scene

MIN_RESOLUTION = 8
MAX_RESOLUTION = 2048       # voxels across: 2048 already needs tens of GB for a busy scene's band
BRICK = 8                   # voxels per side of the finest brick (an OpenVDB leaf node)
PAD_VOXELS = 4              # nodes of outside around the extent: the surface never touches the border
MARGIN = 0.025              # of the largest side, added on every side of the bounds
BAND_VOXELS = 3.0           # narrow-band half width (OpenVDB's LEVEL_SET_HALF_WIDTH)
CHUNK_BRICKS = 8            # bricks per side of a marching-cubes chunk
FEATURE_COS = math.cos(math.radians(35.0))   # a vertex whose neighbours' normals turn more is on a crease

Field = Callable[[np.ndarray], np.ndarray]
Progress = Callable[[float], None]


class BakeError(SDFError):
    """The scene or the settings cannot be baked (nothing bounded, a bad resolution)."""


class BakeCancelled(BakeError):
    pass


def check_resolution(resolution: int) -> int:
    if not isinstance(resolution, (int, np.integer)) or isinstance(resolution, bool):
        raise BakeError(f"resolution {resolution!r}: give a whole number of voxels")
    if not MIN_RESOLUTION <= resolution <= MAX_RESOLUTION:
        raise BakeError(f"resolution {resolution}: give {MIN_RESOLUTION} to {MAX_RESOLUTION} voxels across")
    return int(resolution)


# ---- the grid ------------------------------------------------------------------------------

def _part_bound(fn: FlatNode) -> Aabb | None:
    """The node's bound, or where it is unbounded the union of its bounded parts' bounds (in the
    same coordinates as fn.bound)."""
    if fn.bound is not None or fn.is_empty:
        return None if fn.is_empty else fn.bound
    parts = [b for b in (_part_bound(c) for c in fn.live_children) if b is not None]
    if not parts:
        return None
    inner = union_bounds(parts)
    return transform_aabb(fn.composite, inner) if fn.spec.has_space else inner


def bake_extent(scene: Scene) -> tuple[Aabb, bool]:
    """(lo, hi) to bake, and whether the field must be clipped to it (some part is unbounded)."""
    flat = flatten(scene)
    live = flat.live_roots
    if not live:
        raise BakeError(f"scene '{scene.name}': the SDF tree is empty, nothing to bake")
    if flat.bound is not None:
        return flat.bound, False
    parts = [b for b in (_part_bound(r) for r in live) if b is not None]
    if not parts:
        raise BakeError(f"scene '{scene.name}': every part is unbounded (a plane, an endless repetition); "
                        f"add a bounded node to give the bake an extent")
    return union_bounds(parts), True


@dataclass(frozen=True)
class Grid:
    """Nodes origin + voxel * (i, j, k), 0 <= i < shape[0] ...; shape is a multiple of BRICK."""
    origin: np.ndarray
    voxel: float
    shape: tuple[int, int, int]
    clip: Aabb | None = None          # the field is intersected with this box (unbounded scenes)
    resolution: int = 0

    @property
    def bricks(self) -> tuple[int, int, int]:
        return tuple(s // BRICK for s in self.shape)

    @property
    def band(self) -> float:
        return BAND_VOXELS * self.voxel

    def points(self, ijk) -> np.ndarray:
        return self.origin + self.voxel * np.asarray(ijk, dtype=np.float64)

    def clip_field(self, points: np.ndarray, d: np.ndarray) -> np.ndarray:
        if self.clip is None:
            return d
        lo, hi = self.clip
        c, r = 0.5 * (lo + hi), 0.5 * (hi - lo)
        q = np.abs(np.asarray(points, np.float64) - c) - r
        box = np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)
        return np.maximum(d, box)


def grid_for(scene: Scene, resolution: int) -> Grid:
    """`resolution` voxels across the largest side of the scene's extent (plus its margin)."""
    resolution = check_resolution(resolution)
    (lo, hi), clipped = bake_extent(scene)
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    side = float((hi - lo).max())
    if not math.isfinite(side) or side <= 0:
        raise BakeError(f"scene '{scene.name}': its bounds are empty or not finite, nothing to bake")
    lo, hi = lo - MARGIN * side, hi + MARGIN * side
    voxel = float((hi - lo).max()) / resolution
    nodes = np.ceil((hi - lo) / voxel - 1e-9).astype(int) + 1 + 2 * PAD_VOXELS
    shape = tuple(int(-(-n // BRICK) * BRICK) for n in nodes)
    return Grid(origin=lo - PAD_VOXELS * voxel, voxel=voxel, shape=shape, clip=(lo, hi) if clipped else None,
                resolution=resolution)


# ---- the narrow band -----------------------------------------------------------------------

@dataclass
class Band:
    """The field sampled at every node of the bricks near the surface. Elsewhere only its sign is
    known (`sign`, one per brick): there |field| exceeds the band width."""
    grid: Grid
    bricks: np.ndarray                 # (M, 3) brick coordinates of the sampled bricks
    values: np.ndarray                 # (M, B, B, B) float32 field values at their nodes
    sign: np.ndarray                   # (bx, by, bz) int8, +1 outside, -1 inside, per brick
    evaluations: int = 0               # field evaluations it took
    index: np.ndarray = field(init=False)

    def __post_init__(self):
        self.index = np.full(self.grid.bricks, -1, dtype=np.int64)
        if len(self.bricks):
            self.index[tuple(self.bricks.T)] = np.arange(len(self.bricks))

    def node_ijk(self, brick: int) -> np.ndarray:
        return self.bricks[brick] * BRICK


def sample_band(grid: Grid, field_fn: Field, progress: Progress = lambda f: None,
                cancelled: Callable[[], bool] = lambda: False) -> Band:
    """Coarse to fine: a brick's centre value decides whether its subtree can hold the band
    (|d| <= half diagonal + band, the field being 1-Lipschitz), so empty space costs one
    evaluation per coarse brick. The finest bricks that survive are sampled at every node."""
    nb = np.array(grid.bricks)
    levels = max(0, int(math.ceil(math.log2(max(nb.max() / 4.0, 1.0)))))
    sign = np.ones(tuple(nb), dtype=np.int8)
    f = 2 ** levels
    cand = np.stack(np.meshgrid(*[np.arange(-(-n // f)) for n in nb], indexing="ij"), -1).reshape(-1, 3)
    evaluations = 0
    children = np.stack(np.meshgrid(*[np.arange(2)] * 3, indexing="ij"), -1).reshape(-1, 3)
    for level in range(levels, -1, -1):
        f = 2 ** level
        size = BRICK * f                                    # nodes per side of a brick at this level
        centres = grid.points(cand * size + (size - 1) / 2.0)
        d = grid.clip_field(centres, np.asarray(field_fn(centres), np.float64))
        evaluations += len(cand)
        reach = (size - 1) / 2.0 * math.sqrt(3.0) * grid.voxel + grid.band
        near = np.abs(d) <= reach
        far, far_sign = cand[~near], np.where(d[~near] < 0, -1, 1).astype(np.int8)
        if len(far):
            offs = np.stack(np.meshgrid(*[np.arange(f)] * 3, indexing="ij"), -1).reshape(-1, 3)
            fine = (far[:, None, :] * f + offs[None]).reshape(-1, 3)
            s = np.repeat(far_sign, len(offs))
            ok = (fine < nb).all(axis=1)
            sign[tuple(fine[ok].T)] = s[ok]
        cand = cand[near]
        if level:
            cand = (cand[:, None, :] * 2 + children[None]).reshape(-1, 3)
            cand = cand[(cand < nb).all(axis=1)]
        progress(0.3 * (levels - level + 1) / (levels + 1))
        if cancelled():
            raise BakeCancelled("bake cancelled while sampling the field, nothing written")
    # every node of the surviving finest bricks, in batches
    local = np.stack(np.meshgrid(*[np.arange(BRICK)] * 3, indexing="ij"), -1).reshape(-1, 3)
    values = np.empty((len(cand), BRICK ** 3), dtype=np.float32)
    per_batch = max(1, (1 << 21) // BRICK ** 3)
    for start in range(0, len(cand), per_batch):
        part = cand[start:start + per_batch]
        pts = grid.points((part[:, None, :] * BRICK + local[None]).reshape(-1, 3))
        d = grid.clip_field(pts, np.asarray(field_fn(pts), np.float64))
        values[start:start + len(part)] = d.reshape(len(part), -1)
        evaluations += len(pts)
        progress(0.3 + 0.4 * min(1.0, (start + per_batch) / max(len(cand), 1)))
        if cancelled():
            raise BakeCancelled("bake cancelled while sampling the field, nothing written")
    return Band(grid, cand.astype(np.int64), values.reshape(-1, BRICK, BRICK, BRICK), sign, evaluations)


def dense_block(band: Band, brick_lo, brick_count) -> np.ndarray:
    """The nodes of bricks brick_lo .. brick_lo + brick_count - 1 (clipped to the grid) as a dense
    array: sampled values, or the band width with the brick's sign where nothing was sampled."""
    nb = np.array(band.grid.bricks)
    lo = np.asarray(brick_lo)
    hi = np.minimum(lo + brick_count, nb)
    n = hi - lo
    bg = np.float32(band.grid.band * 2.0)
    sl = tuple(slice(a, b) for a, b in zip(lo, hi))
    block = np.broadcast_to((band.sign[sl].astype(np.float32) * bg)[..., None, None, None],
                            tuple(n) + (BRICK,) * 3).copy()
    idx = band.index[sl]
    have = idx >= 0
    block[have] = band.values[idx[have]]
    return block.transpose(0, 3, 1, 4, 2, 5).reshape(tuple(n * BRICK))


# ---- marching cubes ------------------------------------------------------------------------

def marching_cubes(band: Band, progress: Progress = lambda f: None,
                   cancelled: Callable[[], bool] = lambda: False) -> tuple[np.ndarray, np.ndarray]:
    """scikit-image's marching cubes over chunks of the band; vertices on the same grid edge in
    neighbouring chunks are one vertex. Returns world vertices (V, 3) and faces (F, 3), outward."""
    try:
        from skimage.measure import marching_cubes as skimage_mc
    except ImportError:
        raise BakeError("baking a mesh needs scikit-image (pip install scikit-image; the extension does not "
                        "bundle it yet): bake to OpenVDB instead") from None
    grid = band.grid
    shape = np.array(grid.shape)
    eps = np.float32(1e-3 * grid.voxel)
    keys_all, faces_all = [], []
    nb = np.array(grid.bricks)
    if not len(band.bricks):
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    chunks = np.unique(band.bricks // CHUNK_BRICKS, axis=0)
    for n, chunk in enumerate(chunks):
        lo = chunk * CHUNK_BRICKS
        block = dense_block(band, lo, np.minimum(CHUNK_BRICKS + 1, nb - lo))
        cells = np.minimum(CHUNK_BRICKS * BRICK + 1, shape - lo * BRICK)
        vol = block[:cells[0], :cells[1], :cells[2]]
        # a node exactly on the surface would put one vertex on several edges: move it off by a hair
        vol = np.where(np.abs(vol) < eps, eps, vol)
        if vol.min() >= 0 or vol.max() <= 0 or min(vol.shape) < 2:
            continue
        verts, faces, _n, _v = skimage_mc(vol, level=0.0, gradient_direction="descent", allow_degenerate=True)
        verts = verts.astype(np.float64)
        base = np.floor(verts)
        frac = verts - base
        axis = np.argmax(frac, axis=1)
        t = frac[np.arange(len(frac)), axis]
        ijk = base.astype(np.int64) + lo * BRICK
        key = ((ijk[:, 0] * shape[1] + ijk[:, 1]) * shape[2] + ijk[:, 2]) * 3 + axis
        keys_all.append(np.stack([key, np.round(t * 2 ** 30).astype(np.int64)], 1))
        faces_all.append(faces.astype(np.int64) + sum(len(k) for k in keys_all[:-1]))
        progress(0.7 + 0.1 * (n + 1) / len(chunks))
        if cancelled():
            raise BakeCancelled("bake cancelled while meshing, nothing written")
    if not keys_all:
        return np.zeros((0, 3)), np.zeros((0, 3), np.int64)
    keyt = np.concatenate(keys_all)
    faces = np.concatenate(faces_all)
    uniq, first, inverse = np.unique(keyt[:, 0], return_index=True, return_inverse=True)
    key, t = uniq, keyt[first, 1] / 2 ** 30
    axis = key % 3
    node = key // 3
    ijk = np.stack([node // (shape[1] * shape[2]), (node // shape[2]) % shape[1], node % shape[2]], 1).astype(float)
    ijk[np.arange(len(ijk)), axis] += t
    faces = inverse.reshape(-1)[faces]
    faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])]
    return grid.points(ijk), faces


# ---- onto the surface ----------------------------------------------------------------------

def gradient_points(points: np.ndarray, step: float) -> np.ndarray:
    """The 6 central-difference points of every point, (6N, 3): +x, -x, +y, -y, +z, -z."""
    offs = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float) * step
    return (points[:, None, :] + offs[None]).reshape(-1, 3)


def project(verts: np.ndarray, field_fn: Field, voxel: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Newton steps along the field's gradient: p <- p - d g / |g|^2 (the gradient by central
    differences at the start, kept for the second step). Returns (points, |d| there, unit normals)."""
    if not len(verts):
        return verts, np.zeros(0), np.zeros((0, 3))
    step = 0.05 * voxel
    vals = field_fn(np.concatenate([verts, gradient_points(verts, step)]))
    n = len(verts)
    d0 = vals[:n]
    g = (vals[n:].reshape(n, 3, 2) @ np.array([1.0, -1.0])) / (2 * step)
    g2 = np.maximum((g * g).sum(axis=1), 1e-12)
    p1 = verts - (d0 / g2)[:, None] * g
    d1 = field_fn(p1)
    p2 = p1 - (d1 / g2)[:, None] * g
    d2 = field_fn(p2)
    best = np.where((np.abs(d2) <= np.abs(d1))[:, None], p2, p1)
    dbest = np.minimum(np.abs(d1), np.abs(d2))
    keep = np.abs(d0) <= dbest                       # a step that made it worse (a medial axis) is not taken
    best[keep], dbest[keep] = verts[keep], np.abs(d0[keep])
    normals = g / np.sqrt(g2)[:, None]
    return best, dbest, normals


def half_voxel_shift(verts: np.ndarray, field_fn: Field, voxel: float) -> np.ndarray:
    """The per-axis shift, 0 or -voxel/2, that best puts `verts` on the surface: the translation t
    minimising sum (d(v) + g(v).t)^2, each axis snapped to whichever of the two it is nearer.
    (Volume to Mesh in Blender 4.2 and 4.5 puts its vertices half a voxel up every axis, seen with
    bpy 4.2.23 and 4.5.18; 5.0.1 does not.) An axis the normals do not constrain stays 0."""
    shift = np.zeros(3)
    if len(verts) < 4:
        return shift
    step = 0.05 * voxel
    vals = field_fn(np.concatenate([verts, gradient_points(verts, step)]))
    n = len(verts)
    d = vals[:n]
    g = (vals[n:].reshape(n, 3, 2) @ np.array([1.0, -1.0])) / (2 * step)
    t = np.linalg.lstsq(g, -d, rcond=1e-6)[0]
    shift[np.abs(t + 0.5 * voxel) < np.abs(t)] = -0.5 * voxel
    return shift


def vertex_edges(faces: np.ndarray) -> np.ndarray:
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.concatenate([e, e[:, ::-1]])


def sharpen(verts: np.ndarray, normals: np.ndarray, faces: np.ndarray, field_fn: Field,
            voxel: float) -> tuple[np.ndarray, int]:
    """Sharp edges and corners back (dual contouring's QEF on marching cubes' vertices): where the
    normals around a vertex turn by more than FEATURE_COS, the vertex moves to the point that best
    meets the tangent planes of its ring (its own and its neighbours': an edge line, or a corner),
    as near as the planes allow to where it was. A move is kept only if it lands on the surface
    and stays within 1.5 voxels. Returns the vertices and how many moved."""
    if not len(faces):
        return verts, 0
    e = vertex_edges(faces)
    spread = np.ones(len(verts))
    np.minimum.at(spread, e[:, 0], (normals[e[:, 0]] * normals[e[:, 1]]).sum(axis=1))
    feature = np.flatnonzero(spread < FEATURE_COS)
    if not len(feature):
        return verts, 0
    ring = np.concatenate([e[np.isin(e[:, 0], feature)], np.stack([feature, feature], 1)])
    slot = np.searchsorted(feature, ring[:, 0])
    nj, pj = normals[ring[:, 1]], verts[ring[:, 1]]
    a = np.zeros((len(feature), 3, 3))
    b = np.zeros((len(feature), 3))
    np.add.at(a, slot, nj[:, :, None] * nj[:, None, :])
    np.add.at(b, slot, nj * (nj * pj).sum(axis=1, keepdims=True))
    x0 = verts[feature]
    w, v = np.linalg.eigh(a)
    rhs = np.einsum("nji,nj->ni", v, b - np.einsum("nij,nj->ni", a, x0))
    inv = np.where(w > 0.1 * w[:, -1:], 1.0 / np.maximum(w, 1e-30), 0.0)
    x = x0 + np.einsum("nij,nj->ni", v, inv * rhs)
    d = np.abs(field_fn(x))
    ok = (np.linalg.norm(x - x0, axis=1) <= 1.5 * voxel) & (d <= 1e-3 * voxel)
    out = verts.copy()
    out[feature[ok]] = x[ok]
    return out, int(ok.sum())


# ---- mesh checks and files -----------------------------------------------------------------

@dataclass
class Mesh:
    vertices: np.ndarray              # (V, 3) world
    faces: np.ndarray                 # (F, 3) outward
    colors: np.ndarray                # (V, 3) linear rgb
    voxel: float = 0.0
    stats: dict = field(default_factory=dict)


def boundary_edge_count(faces: np.ndarray) -> int:
    """Edges not shared by exactly two faces (0 for a closed 2-manifold-like mesh)."""
    if not len(faces):
        return 0
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _u, counts = np.unique(e, axis=0, return_counts=True)
    return int((counts != 2).sum())


def mesh_volume(verts: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
