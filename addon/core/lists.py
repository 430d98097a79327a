"""Region lists of an instanced program: per screen tile and per cell of space, the members of a
context that can matter there (core/instanced.py reads them through its ranges' slots).

On llvmpipe a loop stops once no lane of an 8-lane group is left in it, so a loop over a list
costs the list, not the scene (docs/performance.md); a GPU warp walks a list its lanes share.
Two kinds of region, built here with numpy each time what they depend on changes:

- **Tiles** (primary rays, their normals and materials, the skipping pre-pass's cones): per
  tile of `size` x `size` pixels, the members whose bound (widened by a smooth fold's blend)
  meets the tile's frustum, widened by a margin of pixels that holds the normals' samples and
  the pre-pass's cone. Every such ray stays inside its tile's frustum, and a member left out
  has no solid there (nor, for a smooth fold, a blend), so each ray meets what it would meet
  with every member: the image of the unlisted field, up to the hit threshold. Rebuilt when
  the camera or a listed member's bound moves.
- **Cells** (shadow rays, ambient occlusion, bakes: rays that leave their tile): a grid over
  the listed members' bounds, grown by a margin. Per cell and context (of a MIN fold), the
  members that can be the nearest somewhere in the cell: those whose bound, scaled by their
  tightness, comes within tau of the cell, where tau is the smallest distance at which some
  member with a solid is sure to be (its bound's farthest point), capped at `reach`; and a
  lower bound `lex` on every other member's field in the cell. The program takes
  min(field of the listed members, lex): where the field is below lex that is the field of all
  members, bit for bit, and lex is at least `reach` wherever the cap is what cut the list off,
  so the renderer passes as `reach` how far from a surface a shadow's penumbra or the occlusion
  looks (beyond it a larger field changes nothing). Outside the grid a point is at least its
  distance to the grid plus the margin from every member not listed in the nearest cell.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .bounds import expand
from .camera import camera_frame, view_plane
from .catalog import COMBINE, CUTTERS, MEMBERS, MODIFIER, PRIMITIVE
from .flatten import DATA_WIDTH
from .scene import Camera

LIST_MIN = 4              # contexts with fewer members evaluate them all (a list saves little there)
MAX_TILE_SLOTS = 64       # listed ranges per tile (the largest contexts first)
MAX_CELL_SLOTS = 64
CELLS_PER_MEMBER = 2.0    # the grid's resolution: about this many cells per listed member
MAX_CELLS = 1 << 17


@dataclass(frozen=True)
class TileSpec:
    """What a frame's tiles depend on, besides the members' bounds."""
    camera: Camera
    width: int
    height: int
    size: int                      # pixels per side of a tile
    margin: float                  # pixels the frustum is widened by

    @property
    def tiles_x(self) -> int:
        return -(-self.width // self.size)

    @property
    def tiles_y(self) -> int:
        return -(-self.height // self.size)


@dataclass
class RegionLists:
    """One kind of region's lists: the table (per region and slot: first, count, lex) and the entries."""
    table: np.ndarray              # (n, 4) float32
    entries: np.ndarray            # int32 node blocks, to follow the member list in the lists texture
    slots: int
    build_ms: float = 0.0
    pairs: int = 0                 # (region, member) pairs tested
    uniforms: dict = field(default_factory=dict)
    grid: object = None            # cells: the CellGrid

    def table_texture(self) -> np.ndarray:
        rows = max(1, -(-len(self.table) // DATA_WIDTH))
        out = np.zeros((rows * DATA_WIDTH, 4), dtype=np.float32)
        out[:len(self.table)] = self.table
        return out.reshape(rows, DATA_WIDTH, 4)


# ---- which ranges get lists ----------------------------------------------------------------------

def assign_slots(contexts, kind: str) -> list:
    """Give the ranges of the largest listable contexts (of LIST_MIN members or more) a tile or cell
    slot: structure only, so a move keeps them. Returns the listed (context, slot) pairs in order."""
    attr = "listable_tiles" if kind == "tiles" else "listable_cells"
    cap = MAX_TILE_SLOTS if kind == "tiles" else MAX_CELL_SLOTS
    eligible = [c for c in contexts if getattr(c, attr) and c.member_count >= LIST_MIN]
    eligible.sort(key=lambda c: -c.member_count)
    listed = []
    for c in eligible:
        if len(listed) + len(c.slots) > cap:
            continue
        for s in c.slots:
            setattr(s, "tile_slot" if kind == "tiles" else "cell_slot", len(listed))
            listed.append((c, s))
    return listed


def _member_boxes(listed, widen: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For every member of the listed ranges: its slot, position in its range, node block, world box
    (lo, hi; inf where unbounded), widened by its context's blend over its tightness when `widen`."""
    slot, pos, base, lo, hi = [], [], [], [], []
    for k, (ctx, s) in enumerate(listed):
        for i, m in enumerate(s.members):
            b = m.bound
            if b is not None and widen and ctx.blend > 0.0:
                b = expand(b, ctx.blend / max(m.tightness, 1e-12))
            slot.append(k)
            pos.append(i)
            base.append(m.base)
            lo.append(b[0] if b is not None else (-np.inf,) * 3)
            hi.append(b[1] if b is not None else (np.inf,) * 3)
    n = len(slot)
    return (np.asarray(slot, np.int64), np.asarray(pos, np.int64), np.asarray(base, np.int64),
            np.asarray(lo, np.float64).reshape(n, 3), np.asarray(hi, np.float64).reshape(n, 3))


def _table(keys: np.ndarray, order_key: np.ndarray, values: np.ndarray, regions: int, slots: int,
           lex: np.ndarray | None = None, tightness: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Sort (region*slots + slot) keys, then by the member's place in its range: the table and entries."""
    order = np.lexsort((order_key, keys))
    keys, entries = keys[order], values[order]
    counts = np.bincount(keys, minlength=regions * slots)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    table = np.zeros((regions * slots, 4), dtype=np.float32)
    table[:, 0] = starts
    table[:, 1] = counts
    if lex is not None:
        table[:, 2] = lex
    if tightness is not None:
        table[:, 3] = tightness
    return table, entries.astype(np.int32)


# ---- tiles ---------------------------------------------------------------------------------------

def tile_rects(spec: TileSpec, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(n, 4) int64 tile rectangles (x0, y0, x1, y1, inclusive; x0 > x1: none) of world boxes."""
    n = len(lo)
    cam = spec.camera
    vp = view_plane(cam, spec.width, spec.height)
    m = camera_frame(cam)
    out = np.zeros((n, 4), dtype=np.int64)
    full = np.array([0, 0, spec.tiles_x - 1, spec.tiles_y - 1])
    unbounded = ~np.isfinite(lo).all(axis=1) | ~np.isfinite(hi).all(axis=1)
    out[unbounded] = full
    idx = np.nonzero(~unbounded)[0]
    if len(idx):
        bits = np.array([[(c >> a) & 1 for a in range(3)] for c in range(8)], dtype=bool)     # (8, 3)
        pts = np.where(bits[None], hi[idx][:, None, :], lo[idx][:, None, :])                  # (k, 8, 3)
        local = (pts - m[:3, 3]) @ m[:3, :3]                                                  # camera space
        depth = -local[..., 2]
        if vp.ortho:
            x, y = local[..., 0], local[..., 1]
            behind = np.zeros(len(idx), dtype=bool)
        else:
            behind = (depth <= 1e-9).any(axis=1)                # some corner at or behind the camera plane
            safe = np.where(depth > 1e-9, depth, 1.0)
            x, y = local[..., 0] / safe, local[..., 1] / safe
        px0 = (x.min(axis=1) - vp.xmin) / vp.width * spec.width - spec.margin
        px1 = (x.max(axis=1) - vp.xmin) / vp.width * spec.width + spec.margin
        py0 = (y.min(axis=1) - vp.ymin) / vp.height * spec.height - spec.margin
        py1 = (y.max(axis=1) - vp.ymin) / vp.height * spec.height + spec.margin
        rect = np.stack([np.floor(px0 / spec.size), np.floor(py0 / spec.size),
                         np.floor(px1 / spec.size), np.floor(py1 / spec.size)], axis=1)
        rect = np.clip(rect, -1, [spec.tiles_x, spec.tiles_y, spec.tiles_x, spec.tiles_y]).astype(np.int64)
        offscreen = (rect[:, 2] < 0) | (rect[:, 3] < 0) | (rect[:, 0] >= spec.tiles_x) | (rect[:, 1] >= spec.tiles_y)
        # nothing of it between the clip planes: no ray of the frame reaches it
        clipped = (depth.max(axis=1) < cam.clip_start) | (depth.min(axis=1) > cam.clip_end)
        rect[:, 0:2] = np.maximum(rect[:, 0:2], 0)
        rect[:, 2] = np.minimum(rect[:, 2], spec.tiles_x - 1)
        rect[:, 3] = np.minimum(rect[:, 3], spec.tiles_y - 1)
        rect[behind] = full
        none = (offscreen | clipped) & ~behind
        rect[none] = (1, 1, 0, 0)
        out[idx] = rect
    return out


def build_tiles(listed, spec: TileSpec) -> RegionLists:
    import time
    t0 = time.perf_counter()
    slots = len(listed)
    regions = spec.tiles_x * spec.tiles_y
    slot, pos, base, lo, hi = _member_boxes(listed, widen=True)
    rects = tile_rects(spec, lo, hi) if len(slot) else np.zeros((0, 4), np.int64)
    w = np.maximum(rects[:, 2] - rects[:, 0] + 1, 0)
    h = np.maximum(rects[:, 3] - rects[:, 1] + 1, 0)
    n = w * h
    total = int(n.sum())
    member = np.repeat(np.arange(len(slot)), n)
    first = np.repeat(np.cumsum(n) - n, n)
    i = np.arange(total) - first
    ww = w[member]
    tx = rects[member, 0] + i % np.maximum(ww, 1)
    ty = rects[member, 1] + i // np.maximum(ww, 1)
    keys = (ty * spec.tiles_x + tx) * slots + slot[member]
    table, entries = _table(keys, pos[member], base[member], regions, slots)
    ms = (time.perf_counter() - t0) * 1e3
    return RegionLists(table, entries, slots, ms, total,
                       {"uTileSlots": slots, "uTileSize": spec.size, "uTilesX": spec.tiles_x})


# ---- cells ---------------------------------------------------------------------------------------

def surely_solid(fn) -> bool:
    """Whether a node's solid is sure to be somewhere inside its bound (so a point is at most the
    bound's farthest point away from it): primitives that have not been scaled to nothing, and the
    operators that keep or grow their operands' solids; not subtractions and intersections, which
    may leave nothing."""
    if fn.is_empty:
        return False
    if fn.category == PRIMITIVE:
        return True
    live = fn.live_children
    if fn.category == COMBINE:
        if fn.spec.plain_union or fn.spec.operands == MEMBERS:
            return any(surely_solid(c) for c in live)
        return False
    if fn.category == MODIFIER and fn.spec.bound_grow is None:
        return False                 # a modifier that may carve its operands away
    return any(surely_solid(c) for c in live)


@dataclass(frozen=True)
class CellGrid:
    origin: np.ndarray             # the grid's lower corner
    size: np.ndarray               # one cell's size per axis
    dims: tuple[int, int, int]
    margin: float                  # how far the grid reaches beyond the listed members' bounds
    reach: float                   # the field is exact wherever it is below this (see build_cells)

    @property
    def count(self) -> int:
        return self.dims[0] * self.dims[1] * self.dims[2]


REACH_CELLS = 2            # every member is tested against the cells within this many cells of its bound


def make_grid(lo: np.ndarray, hi: np.ndarray, members: int) -> CellGrid | None:
    """A grid of cubes over the bounded members' boxes, about CELLS_PER_MEMBER per member, grown by
    REACH_CELLS on every side; None when no member is bounded."""
    finite = np.isfinite(lo).all(axis=1) & np.isfinite(hi).all(axis=1)
    if not finite.any():
        return None
    blo, bhi = lo[finite].min(axis=0), hi[finite].max(axis=0)
    ext = np.maximum(bhi - blo, 1e-6)
    target = max(8.0, CELLS_PER_MEMBER * members)
    # the side whose cubes number about `target` over the box (flat boxes: one layer, as thick as the box)
    h = float(ext.max())
    for _ in range(64):
        if np.prod(np.maximum(1, np.ceil(ext / h))) >= target:
            break
        h *= 0.8
    while True:
        dims = np.maximum(1, np.ceil(ext / h)).astype(np.int64) + 2 * REACH_CELLS
        if int(np.prod(dims)) <= MAX_CELLS:
            break
        h *= 1.25
    origin = blo - REACH_CELLS * h
    return CellGrid(origin, np.full(3, h), (int(dims[0]), int(dims[1]), int(dims[2])), REACH_CELLS * h,
                    REACH_CELLS * h)


def _segments(keys: np.ndarray):
    """For keys sorted ascending: the first index of every run and the run's key."""
    if not len(keys):
        return np.zeros(0, np.int64), keys
    first = np.nonzero(np.concatenate([[True], keys[1:] != keys[:-1]]))[0]
    return first, keys[first]


def build_cells(listed, reach: float | None = None) -> RegionLists:
    """Exact-value cell lists of the listed ranges (of MIN contexts).

    Per cell and context, with L a member's field's lower bound over the cell (its tightness times
    the distance from the cell to its box) and U an upper bound (the distance to the farthest point
    of its box, for a member sure to have a solid there): a floor, at most the L of every member not
    tested against the cell (those more than REACH_CELLS cells away: their tightness times that
    distance; far from every member, the distance transform of the grid's occupied cells gives
    more); tau = min(floor, the smallest U); the members with L <= tau are listed, sorted by L, and
    lex = min(floor, the L of every tested member left out) bounds the rest. The program takes
    min(listed, lex) and stops a list at the first L that is not below what it has so far, so the
    field is the field of every member wherever it is below lex (at least REACH_CELLS cells' size
    times the tightness near members, more farther away), and a lower bound everywhere.
    `reach` is how far the shading needs it exact (recorded; the grid's is REACH_CELLS cells)."""
    import time
    from scipy.ndimage import distance_transform_edt
    t0 = time.perf_counter()
    slots = len(listed)
    slot, pos, base, lo, hi = _member_boxes(listed, widen=False)
    tight = np.clip(np.array([m.tightness for _, s in listed for m in s.members], dtype=np.float64), 1e-6, 1.0)
    solid = np.array([surely_solid(m) for _, s in listed for m in s.members], dtype=bool)
    ctx_ids: dict[int, int] = {}
    ctx_of_slot = np.array([ctx_ids.setdefault(id(c), len(ctx_ids)) for c, _ in listed], dtype=np.int64)
    n_ctx = len(ctx_ids)
    ctx = ctx_of_slot[slot] if len(slot) else np.zeros(0, np.int64)
    grid = make_grid(lo, hi, len(slot)) if len(slot) else None
    if grid is None:
        # nothing bounded: one cell, every member listed, nothing left out
        keys = slot
        order = np.lexsort((pos, keys))
        counts = np.bincount(keys, minlength=slots)
        table = np.zeros((slots, 4), dtype=np.float32)
        table[:, 0] = 2 * np.concatenate([[0], np.cumsum(counts)[:-1]])
        table[:, 1] = counts
        table[:, 2] = 1e30
        table[:, 3] = 1.0
        entries = np.stack([base[order], np.zeros(len(order), np.int64)], axis=1).astype(np.int32).reshape(-1)
        uni = {"uCellSlots": slots, "uCellOrigin": (0.0, 0.0, 0.0), "uCellSize": (1e30, 1e30, 1e30),
               "uCellDims": (1, 1, 1), "uCellMargin": 1e30}
        return RegionLists(table, entries, slots, (time.perf_counter() - t0) * 1e3, len(slot), uni)
    h = float(grid.size[0])
    dims = np.array(grid.dims)
    count = grid.count
    bounded = np.isfinite(lo).all(axis=1) & np.isfinite(hi).all(axis=1)
    bidx = np.nonzero(bounded)[0]
    t_ctx = np.ones(n_ctx)
    np.minimum.at(t_ctx, ctx, tight)
    # per context: the floor of lex and tau in every cell (members farther than REACH_CELLS cells)
    floor = np.empty((count, n_ctx))
    for c in range(n_ctx):
        occ = np.zeros(grid.dims[::-1], dtype=bool)           # (z, y, x), as cells are numbered
        mine = bidx[ctx[bidx] == c]
        a0 = np.clip(np.floor((lo[mine] - grid.origin) / h), 0, dims - 1).astype(np.int64)
        a1 = np.clip(np.floor((hi[mine] - grid.origin) / h), 0, dims - 1).astype(np.int64)
        for (x0, y0, z0), (x1, y1, z1) in zip(a0, a1):
            occ[z0:z1 + 1, y0:y1 + 1, x0:x1 + 1] = True
        near = t_ctx[c] * REACH_CELLS * h
        if occ.any():
            # from a cell's points to an occupied cell's: at least the centres' distance less both half diagonals
            far = np.maximum(distance_transform_edt(~occ) - math.sqrt(3.0), 0.0) * h * t_ctx[c]
            floor[:, c] = np.maximum(near, far.reshape(-1))
        else:
            floor[:, c] = 1e30
    floor = floor.reshape(-1)
    # every (cell, member) pair within REACH_CELLS cells of the member's box
    c0 = np.clip(np.floor((lo[bidx] - grid.margin - grid.origin) / h), 0, dims - 1).astype(np.int64)
    c1 = np.clip(np.floor((hi[bidx] + grid.margin - grid.origin) / h), 0, dims - 1).astype(np.int64)
    span = c1 - c0 + 1
    n = span.prod(axis=1)
    total = int(n.sum())
    member = np.repeat(bidx, n)
    i = np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(n) - n, n)
    sx, sy = np.repeat(span[:, 0], n), np.repeat(span[:, 1], n)
    cx = np.repeat(c0[:, 0], n) + i % sx
    cy = np.repeat(c0[:, 1], n) + (i // sx) % sy
    cz = np.repeat(c0[:, 2], n) + i // (sx * sy)
    cell = (cz * dims[1] + cy) * dims[0] + cx
    clo = grid.origin + np.stack([cx, cy, cz], axis=1) * h
    mlo, mhi = lo[member], hi[member]
    gap = np.maximum(np.maximum(mlo - clo - h, clo - mhi), 0.0)
    lower = np.sqrt((gap * gap).sum(axis=1)) * tight[member]              # the member's field is at least this
    far = np.maximum(np.abs(clo + h - mlo), np.abs(mhi - clo))
    upper = np.where(solid[member], np.sqrt((far * far).sum(axis=1)), np.inf)  # some of its solid at most this away
    key = cell * n_ctx + ctx[member]
    order = np.argsort(key, kind="stable")
    key, lower, upper, member, cell = key[order], lower[order], upper[order], member[order], cell[order]
    first, seg_key = _segments(key)
    tau = floor.copy()
    if len(first):
        tau[seg_key] = np.minimum(tau[seg_key], np.minimum.reduceat(upper, first))
    keep = lower <= tau[key]
    lex = floor.copy()
    out_l = np.where(keep, np.inf, lower)
    if len(first):
        lex[seg_key] = np.minimum(lex[seg_key], np.minimum.reduceat(out_l, first))
    # the lists: kept pairs, and every unbounded member in every cell (its L is 0)
    uidx = np.nonzero(~bounded)[0]
    all_cell = np.concatenate([cell[keep], np.repeat(np.arange(count), len(uidx))])
    all_member = np.concatenate([member[keep], np.tile(uidx, count)])
    all_lower = np.concatenate([lower[keep], np.zeros(count * len(uidx))])
    keys = all_cell * slots + slot[all_member]
    o = np.lexsort((all_lower, keys))
    keys, all_member, all_lower = keys[o], all_member[o], all_lower[o]
    counts = np.bincount(keys, minlength=count * slots)
    table = np.zeros((count * slots, 4), dtype=np.float32)
    table[:, 0] = 2 * np.concatenate([[0], np.cumsum(counts)[:-1]])     # two ints an entry: block, L's bits
    table[:, 1] = counts
    table[:, 2] = lex.reshape(count, n_ctx)[:, ctx_of_slot].reshape(-1)
    table[:, 3] = np.tile(t_ctx[ctx_of_slot], count)                      # outside the grid: tightness x distance
    entries = np.stack([base[all_member].astype(np.int32),
                        all_lower.astype(np.float32).view(np.int32)], axis=1).reshape(-1)
    uni = {"uCellSlots": slots, "uCellOrigin": tuple(float(v) for v in grid.origin),
           "uCellSize": tuple(float(v) for v in grid.size), "uCellDims": grid.dims, "uCellMargin": float(grid.margin)}
    out = RegionLists(table, entries, slots, (time.perf_counter() - t0) * 1e3, total + count * len(uidx), uni)
    out.grid = grid
    return out


def shadow_reach(scene, shadow_tmax: float, hardness_max: float, ao_distance: float | None) -> float:
    """How far from a surface the field must be exact for the shading to see it: a soft shadow's
    estimate k d / (t - y) stays at 1 where the field d is at least 2/sqrt(3) t / k (d >= sqrt(3)/2 h,
    t <= the ray's length): the light's radius for a point, spot or area light (k = distance / radius),
    the shadow ray's length times tan(angle / 2) for a sun; ambient occlusion looks out to its distance."""
    from .lights import light_radius
    reach = 0.0
    if scene.render.shadows:
        for li in scene.lights:
            if not li.cast_shadows:
                continue
            if li.type == "SUN":
                inv_k = max(math.tan(0.5 * li.angle), 1.0 / hardness_max)
                reach = max(reach, shadow_tmax * inv_k)
            else:
                reach = max(reach, light_radius(li), shadow_tmax / hardness_max)
    if ao_distance is not None and scene.render.ambient_occlusion:
        reach = max(reach, ao_distance)
    return 2.0 / math.sqrt(3.0) * reach * 1.01
