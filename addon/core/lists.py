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
    """One kind of region's lists: per region and slot a table row (first entry, count, lex, the
    context's tightness) and the entries (node blocks; a cell's entries are pairs: block, bits of L).
    Kept up to date by appending: a region whose list changes gets its new list at the end of the
    entries and its row points there; what it pointed to before is garbage until a compaction."""
    table: np.ndarray              # (regions * slots, 4) float32, first entries counted from the entries' start
    entries: np.ndarray            # int32, `used` of them in use
    slots: int
    build_ms: float = 0.0
    pairs: int = 0                 # (region, member) pairs tested by the last full build
    uniforms: dict = field(default_factory=dict)
    grid: object = None            # cells: the CellGrid
    used: int = 0
    garbage: int = 0
    updates: int = 0               # incremental updates since the last full build
    update_ms: float = 0.0         # the last incremental update's
    dirty_rows: tuple | None = None     # (first, last + 1) table rows changed since the last upload
    dirty_entries: tuple | None = None  # (first, last + 1) entries changed since the last upload
    fresh: bool = True                  # built in full since the last upload (upload it all)

    def __post_init__(self):
        if self.used == 0:
            self.used = len(self.entries)

    def live_entries(self) -> np.ndarray:
        return self.entries[:self.used]

    def _mark(self, rows: np.ndarray, e0: int, e1: int) -> None:
        if len(rows):
            r = (int(rows.min()), int(rows.max()) + 1)
            self.dirty_rows = r if self.dirty_rows is None else (min(r[0], self.dirty_rows[0]), max(r[1], self.dirty_rows[1]))
        if e1 > e0:
            self.dirty_entries = (e0, e1) if self.dirty_entries is None else \
                (min(e0, self.dirty_entries[0]), max(e1, self.dirty_entries[1]))

    def rewrite(self, rows: np.ndarray, counts: np.ndarray, values: np.ndarray, per_entry: int = 1,
                lex: np.ndarray | None = None) -> None:
        """New lists for table rows `rows` (sorted, unique): their `counts` entries, `values` flat
        (per_entry ints each), appended; the old ones become garbage."""
        old = self.table[rows, 1].astype(np.int64) * per_entry
        self.garbage += int(old.sum())
        need = self.used + len(values)
        if need > len(self.entries):
            grown = np.zeros(max(need, 2 * len(self.entries)), dtype=np.int32)
            grown[:self.used] = self.entries[:self.used]
            self.entries = grown
        self.entries[self.used:need] = values
        starts = self.used + np.concatenate([[0], np.cumsum(counts)[:-1]]) * per_entry
        self.table[rows, 0] = starts
        self.table[rows, 1] = counts
        if lex is not None:
            self.table[rows, 2] = lex
        self._mark(rows, self.used, need)
        self.used = need

    def worn(self) -> bool:
        """Mostly garbage: time for a full build."""
        return self.garbage > max(self.used // 2, 4096)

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


class Members:
    """The listed ranges' members in one order: their slot, place in their range, node block, world
    box (widened by a smooth fold's blend over their tightness, for tiles), tightness and whether their
    solid is sure to be somewhere in their box; `where` finds a FlatNode among them."""

    def __init__(self, listed, widen: bool):
        self.fns = [m for _, s in listed for m in s.members]
        self.blend = np.array([c.blend if widen else 0.0 for c, s in listed for _ in s.members], dtype=np.float64)
        self.slot = np.array([k for k, (_, s) in enumerate(listed) for _ in s.members], dtype=np.int64)
        self.pos = np.array([i for _, s in listed for i in range(len(s.members))], dtype=np.int64)
        self.base = np.array([m.base for m in self.fns], dtype=np.int64)
        self.tight = np.clip(np.array([m.tightness for m in self.fns], dtype=np.float64), 1e-6, 1.0)
        self.solid = np.array([surely_solid(m) for m in self.fns], dtype=bool)
        self.where = {fn.index: i for i, fn in enumerate(self.fns)}
        n = len(self.fns)
        self.lo = np.empty((n, 3))
        self.hi = np.empty((n, 3))
        self.refresh(np.arange(n))

    def refresh(self, idx: np.ndarray) -> None:
        for i in idx:
            fn = self.fns[i]
            b = fn.bound
            if b is None:
                self.lo[i], self.hi[i] = -np.inf, np.inf
                continue
            grow = self.blend[i] / max(fn.tightness, 1e-12) if self.blend[i] > 0 else 0.0
            self.lo[i], self.hi[i] = b[0] - grow, b[1] + grow
            self.tight[i] = min(max(fn.tightness, 1e-6), 1.0)

    def positions(self, fns) -> np.ndarray:
        return np.array(sorted({self.where[f.index] for f in fns if f.index in self.where}), dtype=np.int64)

    @property
    def bounded(self) -> np.ndarray:
        return np.isfinite(self.lo).all(axis=1) & np.isfinite(self.hi).all(axis=1)


def _member_boxes(listed, widen: bool):
    m = Members(listed, widen)
    return m.slot, m.pos, m.base, m.lo, m.hi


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


def _rect_pairs(rects: np.ndarray, members: np.ndarray, tiles_x: int):
    """(tile, member) pairs of tile rectangles (x0, y0, x1, y1 inclusive) of the given members."""
    r = rects[members]
    w = np.maximum(r[:, 2] - r[:, 0] + 1, 0)
    h = np.maximum(r[:, 3] - r[:, 1] + 1, 0)
    n = w * h
    member = np.repeat(members, n)
    i = np.arange(int(n.sum()), dtype=np.int64) - np.repeat(np.cumsum(n) - n, n)
    ww = np.repeat(np.maximum(w, 1), n)
    tx = np.repeat(r[:, 0], n) + i % ww
    ty = np.repeat(r[:, 1], n) + i // ww
    return ty * tiles_x + tx, member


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


class TileLists:
    """The tiles' lists of the listed ranges, kept up to date: a move projects the members that
    changed and writes the lists of the tiles their rectangles left or entered; a camera or frame
    change projects them all."""

    def __init__(self, listed, spec: TileSpec):
        import time
        t0 = time.perf_counter()
        self.listed, self.spec = listed, spec
        self.members = Members(listed, widen=True)
        self.rects = tile_rects(spec, self.members.lo, self.members.hi)
        self.lists = self._full()
        self.lists.build_ms = (time.perf_counter() - t0) * 1e3

    def _full(self) -> RegionLists:
        m, spec = self.members, self.spec
        slots = len(self.listed)
        keys_t, member = _rect_pairs(self.rects, np.arange(len(m.fns)), spec.tiles_x)
        keys = keys_t * slots + m.slot[member]
        table, entries = _table(keys, m.pos[member], m.base[member], spec.tiles_x * spec.tiles_y, slots)
        return RegionLists(table, entries, slots, 0.0, len(keys),
                           {"uTileSlots": slots, "uTileSize": spec.size, "uTilesX": spec.tiles_x})

    def update(self, changed_fns, spec: TileSpec) -> bool:
        """Bring the lists up to date with moved members and this frame's tiles; True if a list changed."""
        import time
        t0 = time.perf_counter()
        if spec != self.spec:
            self.spec = spec
            self.members.refresh(np.arange(len(self.members.fns)))
            self.rects = tile_rects(spec, self.members.lo, self.members.hi)
            old = self.lists
            self.lists = self._full()
            self.lists.build_ms = (time.perf_counter() - t0) * 1e3
            return True
        idx = self.members.positions(changed_fns)
        if not len(idx):
            return False
        self.members.refresh(idx)
        new = tile_rects(spec, self.members.lo[idx], self.members.hi[idx])
        moved = np.nonzero((new != self.rects[idx]).any(axis=1))[0]
        if not len(moved):
            return False
        idx, new = idx[moved], new[moved]
        old_keys, _ = _rect_pairs(self.rects, idx, spec.tiles_x)
        self.rects[idx] = new
        new_keys, _ = _rect_pairs(self.rects, idx, spec.tiles_x)
        tiles = np.unique(np.concatenate([old_keys, new_keys]))
        if len(tiles) > 0.25 * spec.tiles_x * spec.tiles_y or self.lists.worn():
            self.lists = self._full()
            self.lists.build_ms = (time.perf_counter() - t0) * 1e3
            return True
        # the affected tiles' lists from every member's rectangle
        m = self.members
        tx, ty = tiles % spec.tiles_x, tiles // spec.tiles_x
        r = self.rects
        inside = ((r[None, :, 0] <= tx[:, None]) & (tx[:, None] <= r[None, :, 2]) &
                  (r[None, :, 1] <= ty[:, None]) & (ty[:, None] <= r[None, :, 3]))
        ti, mi = np.nonzero(inside)
        slots = self.lists.slots
        keys = tiles[ti] * slots + m.slot[mi]
        rows = (tiles[:, None] * slots + np.arange(slots)[None, :]).reshape(-1)
        order = np.lexsort((m.pos[mi], keys))
        keys, mi = keys[order], mi[order]
        counts = np.array([np.count_nonzero(keys == k) for k in rows]) if len(rows) < 64 else \
            np.bincount(np.searchsorted(rows, keys), minlength=len(rows))
        self.lists.rewrite(rows, counts, m.base[mi].astype(np.int32))
        self.lists.updates += 1
        self.lists.update_ms = (time.perf_counter() - t0) * 1e3
        return True


def build_tiles(listed, spec: TileSpec) -> RegionLists:
    return TileLists(listed, spec).lists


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

    def inner(self) -> tuple[np.ndarray, np.ndarray]:
        """Where a listed member's box must stay for the grid to serve it."""
        d = np.array(self.dims) * self.size
        return self.origin + self.margin, self.origin + d - self.margin


REACH_CELLS = 2            # every member is tested against the cells within this many cells of its bound
FAR_CELLS = 8.0            # the bound on the members far from a cell counts at most this many cells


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


class CellLists:
    """Exact-value cell lists of the listed ranges (of MIN contexts), kept up to date.

    Per cell and context, with L a member's field's lower bound over the cell (its tightness times
    the distance from the cell to its box) and U an upper bound (the distance to the farthest point
    of its box, for a member sure to have a solid there): a floor, at most the L of every member not
    tested against the cell (those more than REACH_CELLS cells away: their tightness times that
    distance; farther from every member, the distance transform of the grid's occupied cells, up to
    FAR_CELLS cells); tau = min(floor, the smallest U); the members with L <= tau are listed, sorted
    by L, and lex = min(floor, the L of every tested member left out) bounds the rest. The program
    takes min(listed, lex) and stops a list at the first L that is not below what it has so far, so
    the field is the field of every member wherever it is below lex (at least REACH_CELLS cells'
    size times the tightness near members, more farther away), and a lower bound everywhere.

    A move writes the lists of the cells within REACH_CELLS of the member's old and new box, from
    the members whose boxes occupy the cells around them, and lowers the floor where the member came
    nearer; everything else stays. A member leaving the grid's inner box, many at once, or lists
    mostly garbage build everything again."""

    def __init__(self, listed, reach: float | None = None):
        self.listed = listed
        self.reach_asked = reach
        self.members = Members(listed, widen=False)
        ctx_ids: dict[int, int] = {}
        self.ctx_of_slot = np.array([ctx_ids.setdefault(id(c), len(ctx_ids)) for c, _ in listed], dtype=np.int64)
        self.n_ctx = len(ctx_ids)
        self.slots = len(listed)
        self.full()

    # -- the full build
    def full(self) -> None:
        import time

        from .mathutil import distance_transform as distance_transform_edt   # (SciPy's where installed)
        t0 = time.perf_counter()
        m = self.members
        slots, n_ctx = self.slots, self.n_ctx
        ctx = self.ctx_of_slot[m.slot] if len(m.slot) else np.zeros(0, np.int64)
        self.ctx = ctx
        grid = make_grid(m.lo, m.hi, len(m.fns)) if len(m.fns) else None
        self.grid = grid
        if grid is None:
            keys = m.slot
            order = np.lexsort((m.pos, keys))
            counts = np.bincount(keys, minlength=slots)
            table = np.zeros((slots, 4), dtype=np.float32)
            table[:, 0] = 2 * np.concatenate([[0], np.cumsum(counts)[:-1]])
            table[:, 1] = counts
            table[:, 2] = 1e30
            table[:, 3] = 1.0
            entries = np.stack([m.base[order], np.zeros(len(order), np.int64)], axis=1).astype(np.int32).reshape(-1)
            uni = {"uCellSlots": slots, "uCellOrigin": (0.0, 0.0, 0.0), "uCellSize": (1e30, 1e30, 1e30),
                   "uCellDims": (1, 1, 1), "uCellMargin": 1e30}
            self.lists = RegionLists(table, entries, slots, (time.perf_counter() - t0) * 1e3, len(m.fns), uni)
            return
        h = float(grid.size[0])
        self.h = h
        dims = np.array(grid.dims)
        self.dims = dims
        count = grid.count
        bounded = m.bounded
        bidx = np.nonzero(bounded)[0]
        self.unbounded = np.nonzero(~bounded)[0]
        t_ctx = np.ones(n_ctx)
        np.minimum.at(t_ctx, ctx, m.tight)
        self.t_ctx = t_ctx
        # which cells each bounded member's box occupies (the index the updates find members with)
        a0, a1 = self._cell_box(m.lo[bidx], m.hi[bidx], 0)
        occ_cells, occ_members = self._enumerate(a0, a1, bidx)
        self.occupancy: dict[int, set] = {}
        for c, j in zip(occ_cells.tolist(), occ_members.tolist()):
            self.occupancy.setdefault(c, set()).add(j)
        # per context: the floor (members farther than REACH_CELLS cells; the distance transform far off)
        floor = np.empty((count, n_ctx))
        for c in range(n_ctx):
            occ = np.zeros(count, dtype=bool)
            mine = np.isin(occ_members, np.nonzero(ctx == c)[0])
            occ[occ_cells[mine]] = True
            near = t_ctx[c] * REACH_CELLS * h
            if occ.any():
                # a cell's points are at least the centres' distance less both half diagonals from an occupied cell's
                far = np.maximum(distance_transform_edt(~occ.reshape(grid.dims[::-1])) - math.sqrt(3.0), 0.0)
                far = np.minimum(far, FAR_CELLS) * h * t_ctx[c]
                floor[:, c] = np.maximum(near, far.reshape(-1))
            else:
                floor[:, c] = max(near, FAR_CELLS * h * t_ctx[c])
        self.floor = floor.reshape(-1)
        # every (cell, member) pair within REACH_CELLS cells of the member's box
        c0, c1 = self._cell_box(m.lo[bidx], m.hi[bidx], REACH_CELLS)
        cell, member = self._enumerate(c0, c1, bidx)
        table = np.zeros((count * slots, 4), dtype=np.float32)
        table[:, 3] = np.tile(t_ctx[self.ctx_of_slot], count)       # outside the grid: tightness x distance
        rows, counts, values, lex = self._lists(cell, member, np.arange(count))
        table[rows, 1] = counts
        table[rows, 0] = 2 * np.concatenate([[0], np.cumsum(counts)[:-1]])
        table[rows, 2] = lex
        uni = {"uCellSlots": slots, "uCellOrigin": tuple(float(v) for v in grid.origin),
               "uCellSize": tuple(float(v) for v in grid.size), "uCellDims": grid.dims,
               "uCellMargin": float(grid.margin)}
        self.lists = RegionLists(table, values, slots, (time.perf_counter() - t0) * 1e3, len(cell), uni, grid)

    def _cell_box(self, lo, hi, pad: int):
        c0 = np.clip(np.floor((lo - self.grid.origin) / self.h) - pad, 0, self.dims - 1).astype(np.int64)
        c1 = np.clip(np.floor((hi - self.grid.origin) / self.h) + pad, 0, self.dims - 1).astype(np.int64)
        return c0, c1

    def _enumerate(self, c0, c1, members):
        """Every (cell, member) of the members' cell boxes."""
        span = c1 - c0 + 1
        n = span.prod(axis=1)
        member = np.repeat(members, n)
        i = np.arange(int(n.sum()), dtype=np.int64) - np.repeat(np.cumsum(n) - n, n)
        sx, sy = np.repeat(span[:, 0], n), np.repeat(span[:, 1], n)
        cx = np.repeat(c0[:, 0], n) + i % sx
        cy = np.repeat(c0[:, 1], n) + (i // sx) % sy
        cz = np.repeat(c0[:, 2], n) + i // (sx * sy)
        return (cz * self.dims[1] + cy) * self.dims[0] + cx, member

    def _lists(self, cell, member, cells):
        """The lists of `cells` (sorted, unique) from their (cell, member) pairs: table rows, counts per
        row, entries (pairs of ints), lex per row."""
        m, n_ctx, slots = self.members, self.n_ctx, self.slots
        grid, h = self.grid, self.h
        cz, rem = np.divmod(cell, self.dims[0] * self.dims[1])
        cy, cx = np.divmod(rem, self.dims[0])
        clo = grid.origin + np.stack([cx, cy, cz], axis=1) * h
        mlo, mhi = m.lo[member], m.hi[member]
        gap = np.maximum(np.maximum(mlo - clo - h, clo - mhi), 0.0)
        lower = np.sqrt((gap * gap).sum(axis=1)) * m.tight[member]          # the member's field is at least this
        far = np.maximum(np.abs(clo + h - mlo), np.abs(mhi - clo))
        upper = np.where(m.solid[member], np.sqrt((far * far).sum(axis=1)), np.inf)  # some of its solid at most this away
        ctx = self.ctx[member]
        key = cell * n_ctx + ctx
        order = np.argsort(key, kind="stable")
        key, lower, upper, member, cell = key[order], lower[order], upper[order], member[order], cell[order]
        first, seg_key = _segments(key)
        tau = self.floor.copy() if len(cells) == self.grid.count else None
        floor_of = self.floor
        tau_seg = floor_of[seg_key].copy() if len(first) else np.zeros(0)
        if len(first):
            tau_seg = np.minimum(tau_seg, np.minimum.reduceat(upper, first))
        seg_of = np.repeat(np.arange(len(first)), np.diff(np.concatenate([first, [len(key)]]))) if len(first) else \
            np.zeros(0, np.int64)
        keep = lower <= tau_seg[seg_of] if len(first) else np.zeros(0, bool)
        out_l = np.where(keep, np.inf, lower)
        lex_ck = floor_of[(cells[:, None] * n_ctx + np.arange(n_ctx)[None, :]).reshape(-1)].copy()
        if len(first):
            seg_min = np.minimum.reduceat(out_l, first)
            # seg_key (cell * n_ctx + ctx) to its place among the cells' keys
            place = np.searchsorted(cells, seg_key // n_ctx) * n_ctx + seg_key % n_ctx
            lex_ck[place] = np.minimum(lex_ck[place], seg_min)
        # entries: kept pairs and every unbounded member, per (cell, slot), sorted by L
        uidx = self.unbounded
        all_cell = np.concatenate([cell[keep], np.repeat(cells, len(uidx))])
        all_member = np.concatenate([member[keep], np.tile(uidx, len(cells))])
        all_lower = np.concatenate([lower[keep], np.zeros(len(cells) * len(uidx))])
        keys = all_cell * slots + m.slot[all_member]
        o = np.lexsort((all_lower, keys))
        keys, all_member, all_lower = keys[o], all_member[o], all_lower[o]
        rows = (cells[:, None] * slots + np.arange(slots)[None, :]).reshape(-1)
        counts = np.bincount(np.searchsorted(rows, keys), minlength=len(rows)) if len(keys) else np.zeros(len(rows), np.int64)
        values = np.stack([m.base[all_member].astype(np.int32), all_lower.astype(np.float32).view(np.int32)],
                          axis=1).reshape(-1)
        lex_rows = lex_ck.reshape(len(cells), n_ctx)[:, self.ctx_of_slot].reshape(-1)
        return rows, counts, values, lex_rows

    # -- updates
    def update(self, changed_fns) -> bool:
        """Bring the lists up to date with moved members; True if a list changed."""
        import time
        t0 = time.perf_counter()
        m = self.members
        idx = m.positions(changed_fns)
        if not len(idx):
            return False
        old_lo, old_hi = m.lo[idx].copy(), m.hi[idx].copy()
        was_bounded = np.isfinite(old_lo).all(axis=1)
        m.refresh(idx)
        same = (m.lo[idx] == old_lo).all(axis=1) & (m.hi[idx] == old_hi).all(axis=1)
        if same.all():
            return False
        if self.grid is None:
            self.full()
            return True
        lo_in, hi_in = self.grid.inner()
        now_bounded = np.isfinite(m.lo[idx]).all(axis=1)
        inside = (m.lo[idx] >= lo_in).all(axis=1) & (m.hi[idx] <= hi_in).all(axis=1)
        if (was_bounded != now_bounded).any() or not inside[now_bounded].all() or len(idx) > 64 \
                or self.lists.worn():
            self.full()
            return True
        keep = ~same
        idx, old_lo, old_hi = idx[keep], old_lo[keep], old_hi[keep]
        # the occupancy index: the members' old cells out, new cells in
        a0, a1 = self._cell_box(old_lo, old_hi, 0)
        for c, j in zip(*map(np.ndarray.tolist, self._enumerate(a0, a1, idx))):
            self.occupancy.get(c, set()).discard(j)
        a0, a1 = self._cell_box(m.lo[idx], m.hi[idx], 0)
        for c, j in zip(*map(np.ndarray.tolist, self._enumerate(a0, a1, idx))):
            self.occupancy.setdefault(c, set()).add(j)
        # the cells whose lists may change: within REACH_CELLS of an old or a new box
        b0, b1 = self._cell_box(old_lo, old_hi, REACH_CELLS)
        n0, n1 = self._cell_box(m.lo[idx], m.hi[idx], REACH_CELLS)
        cells = np.unique(np.concatenate([self._enumerate(b0, b1, idx)[0], self._enumerate(n0, n1, idx)[0]]))
        # the floor where a member came nearer than it: lowered to its L (cells up to FAR_CELLS away)
        f0, f1 = self._cell_box(m.lo[idx], m.hi[idx], int(math.ceil(FAR_CELLS / max(self.t_ctx.min(), 1e-3))))
        fc, fm = self._enumerate(f0, f1, idx)
        if len(fc):
            cz, rem = np.divmod(fc, self.dims[0] * self.dims[1])
            cy, cx = np.divmod(rem, self.dims[0])
            clo = self.grid.origin + np.stack([cx, cy, cz], axis=1) * self.h
            gap = np.maximum(np.maximum(m.lo[fm] - clo - self.h, clo - m.hi[fm]), 0.0)
            lower = np.sqrt((gap * gap).sum(axis=1)) * m.tight[fm]
            near = self.t_ctx[self.ctx[fm]] * REACH_CELLS * self.h
            key = fc * self.n_ctx + self.ctx[fm]
            lowered = np.maximum(lower, near)
            drop = lowered < self.floor[key]
            if drop.any():
                np.minimum.at(self.floor, key[drop], lowered[drop])
                touched = np.unique(fc[drop])
                # lex of those cells can only come down with the floor
                rows = (touched[:, None] * self.slots + np.arange(self.slots)[None, :]).reshape(-1)
                fl = self.floor[(touched[:, None] * self.n_ctx + self.ctx_of_slot[None, :]).reshape(-1)]
                t = self.lists.table
                t[rows, 2] = np.minimum(t[rows, 2], fl)
                self.lists._mark(rows, 0, 0)
        # the affected cells' lists, from the members occupying the cells around them
        g0 = np.stack(np.unravel_index(cells, self.grid.dims[::-1]), axis=1)[:, ::-1]    # (x, y, z)
        lo_c = np.maximum(g0 - REACH_CELLS, 0)
        hi_c = np.minimum(g0 + REACH_CELLS, self.dims - 1)
        nb, _ = self._enumerate(lo_c, hi_c, np.zeros(len(cells), np.int64))
        span = (hi_c - lo_c + 1).prod(axis=1)
        owner = np.repeat(cells, span)
        pc, pm = [], []
        for c, o in zip(nb.tolist(), owner.tolist()):
            occ = self.occupancy.get(c)
            if occ:
                pc.extend([o] * len(occ))
                pm.extend(occ)
        if pc:
            pairs = np.unique(np.stack([np.asarray(pc, np.int64), np.asarray(pm, np.int64)], axis=1), axis=0)
            cell, member = pairs[:, 0], pairs[:, 1]
        else:
            cell = member = np.zeros(0, np.int64)
        rows, counts, values, lex = self._lists(cell, member, cells)
        self.lists.rewrite(rows, counts, values, per_entry=2, lex=lex)
        self.lists.updates += 1
        self.lists.update_ms = (time.perf_counter() - t0) * 1e3
        return True


def build_cells(listed, reach: float | None = None) -> RegionLists:
    return CellLists(listed, reach).lists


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
