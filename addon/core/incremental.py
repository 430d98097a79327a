"""What a frame reuses of the last one: the scene's generated code and its packed data.

An edit that changes only values (moving an empty, a parameter, a material, a light, the
camera) re-packs the data of the nodes it touched and their ancestors; flattening and code
generation run again only when the structure changes (a node added or removed, operands
reordered, a kind changed, a frame that starts to rotate, a light added, shadows switched).
A scene whose unchanged nodes are the same objects as last time (blender/extract.py's reader
keeps them) costs time in proportion to what changed, not to the scene.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from . import codegen, culling, flatten, instanced
from . import lists as lists_mod
from .flatten import DATA_WIDTH
from .lights import pack_lights
from .scene import Scene


@dataclass
class Prepared:
    gen: codegen.GeneratedScene | instanced.InstancedScene
    data: np.ndarray            # (rows, DATA_WIDTH, 4) float32, as GeneratedScene.pack writes it
    rebuilt: bool               # flattened and generated again
    repacked: int               # nodes whose data was written (all of them after a rebuild)
    ms: float                   # wall time spent here (before any GL work)
    cpu_ms: float               # CPU time of this thread spent here (llvmpipe's threads may share the cores)
    lists: np.ndarray | None = None     # instanced: (rows, DATA_WIDTH) int32, the member list and region lists
    lists_changed: bool = True          # instanced: the lists differ from the last frame's (upload them)
    grew: bool = False                  # instanced: the shape set grew (a new program)
    tables: dict = field(default_factory=dict)          # instanced: uTileTable / uCellTable texture data
    lists_dirty: list = field(default_factory=list)     # instanced: rows of `lists` an update wrote (when not all)
    tables_dirty: dict = field(default_factory=dict)    # instanced: table name -> rows an update wrote
    region_uniforms: dict = field(default_factory=dict)
    tiles: object = None                # instanced: core/lists.RegionLists of the tiles, of the cells
    cells: object = None


class SceneCache:
    """One renderer's last scene, its generated code and data, brought up to date frame by frame."""

    def __init__(self):
        self._scene: Scene | None = None
        self._gen: codegen.GeneratedScene | None = None
        self._data: np.ndarray | None = None
        self._key = None
        self._inflation: dict[int, float] | None = None
        self._defines: dict | None = None
        self._boxes_stale = False               # the culling boxes lag the nodes (no frame read them)

    def prepare(self, scene: Scene, bounds: bool = False, general_frames: frozenset[str] = frozenset(),
                inflation: Callable[[Scene, codegen.GeneratedScene], dict | None] | None = None,
                cull: bool = True, reshaped: frozenset[str] = frozenset()) -> Prepared:
        """`cull`: whether this frame reads the culling boxes (they are packed only then); `reshaped`
        as for flatten."""
        t0, c0 = time.perf_counter(), time.thread_time()
        key = (bounds,)
        gen, data = self._gen, self._data
        changed = None
        # a node's checker switching on or off is a structure change (flatten.refresh), so the
        # scene's CHECKER switch is the last frame's unless the tree is rebuilt
        defines = codegen.structure_defines(scene, checker=bool(self._defines["CHECKER"])) \
            if self._defines is not None else None
        if gen is not None and key == self._key and defines == self._defines:
            if scene.objects is self._scene.objects:
                changed = []
            else:
                changed = flatten.refresh(gen.flat, scene.objects, general_frames, reshaped)
        if changed is None:                       # first frame or a new structure
            gen = codegen.generate(scene, bounds=bounds, general_frames=general_frames, reshaped=reshaped)
            infl = (inflation(scene, gen) if inflation else None) or {}
            data = gen.pack(scene, infl)
            self._gen, self._data, self._key, self._inflation = gen, data, key, infl
            self._defines = codegen.structure_defines(scene)
            self._scene, self._boxes_stale = scene, False
            return Prepared(gen, data, True, len(gen.flat.nodes), (time.perf_counter() - t0) * 1e3,
                            (time.thread_time() - c0) * 1e3)
        infl = (inflation(scene, gen) if inflation else None) or {}
        flat_data = data.reshape(-1, 4)
        if infl != self._inflation:
            changed = gen.flat.nodes              # every factor texel holds the inflation
        for fn in changed:
            flatten.pack_node(flat_data, fn, infl)
        clusters = {fn.cluster for fn in changed if fn.cluster is not None}
        for first, c in clusters:
            flatten.pack_cluster(flat_data, gen.flat.groups[first], c)
        if scene.lights != self._scene.lights:
            lights = pack_lights(scene)
            flat_data[gen.light_base:gen.light_base + len(lights)] = lights
        if gen.cull is not None and gen.cull.slots and (changed or self._boxes_stale):
            if cull:
                boxes = culling.pack_boxes(gen.flat, gen.cull)
                flat_data[gen.cull_base:gen.cull_base + len(boxes)] = boxes
            self._boxes_stale = not cull
        self._scene, self._inflation = scene, infl
        return Prepared(gen, data, False, len(changed), (time.perf_counter() - t0) * 1e3,
                        (time.thread_time() - c0) * 1e3)


@dataclass(frozen=True)
class Regions:
    """What an instanced frame's region lists depend on besides the scene: which lists, the frame's
    tiles (None: no pass reads them) and how far from surfaces the cells' field must be exact."""
    lists: str = "both"                       # TraceSettings.lists
    tiles: lists_mod.TileSpec | None = None
    reach: float = 0.0

    @property
    def cells(self) -> bool:
        return self.lists in ("both", "cells")

    @property
    def use_tiles(self) -> bool:
        return self.lists in ("both", "tiles") and self.tiles is not None


class InstancedCache:
    """One renderer's last instanced scene. A change of values re-packs what changed, as SceneCache
    does; a change of structure (an object added, deleted, reordered, hidden, of another kind) lays
    the scene out again, in the shapes already compiled wherever they cover it, so that only a
    shape the program has no code for compiles (core/instanced.py). The region lists (core/lists.py)
    follow what they depend on: a moved member rewrites the lists of the tiles and cells it touches,
    a camera or frame change projects the tiles' members again, a change of the shading's reach
    builds the cells again. The lists texture holds the member list, then the tiles' and the cells'
    lists, each in room of its own with space to grow, so an update uploads only what it wrote."""

    def __init__(self):
        self.compiled: instanced.ShapeSet | None = None
        self._scene: Scene | None = None
        self._gen: instanced.InstancedScene | None = None
        self._data: np.ndarray | None = None
        self._inflation: dict | None = None
        self._defines: dict | None = None
        self._regions: Regions | None = None
        self._listed_tiles: list = []
        self._listed_cells: list = []
        self._tile_lists: lists_mod.TileLists | None = None
        self._cell_lists: lists_mod.CellLists | None = None
        self._lists: np.ndarray | None = None
        self._room: dict[str, tuple[int, int]] = {}          # region -> (first int, capacity) in the lists texture
        self._tables: dict[str, np.ndarray] = {}

    @property
    def tiles(self) -> lists_mod.RegionLists | None:
        return self._tile_lists.lists if self._tile_lists is not None else None

    @property
    def cells(self) -> lists_mod.RegionLists | None:
        return self._cell_lists.lists if self._cell_lists is not None else None

    def forget(self) -> None:
        """Lay out the next scene from scratch, with its own shapes only."""
        self.__init__()

    def _assign_slots(self, gen: instanced.InstancedScene, regions: Regions) -> None:
        for c in gen.layout.contexts:
            for sl in c.slots:
                sl.tile_slot = sl.cell_slot = -1
        self._listed_tiles = lists_mod.assign_slots(gen.layout.contexts, "tiles") \
            if regions.lists in ("both", "tiles") else []
        self._listed_cells = lists_mod.assign_slots(gen.layout.contexts, "cells") if regions.cells else []

    def prepare(self, scene: Scene, inflation: Callable[[Scene, instanced.InstancedScene], dict | None] | None = None,
                regions: Callable[[instanced.InstancedScene], Regions] | Regions | None = None,
                reshaped: frozenset[str] = frozenset()) -> Prepared:
        """`regions`: the lists this frame reads, or a function of the laid-out scene that gives them
        (the shading's reach depends on its bound)."""
        t0, c0 = time.perf_counter(), time.thread_time()
        gen, data = self._gen, self._data
        changed = None
        defines = codegen.structure_defines(scene, checker=bool(self._defines["CHECKER"])) \
            if self._defines is not None else None
        if gen is not None and defines == self._defines:
            if scene.objects is self._scene.objects:
                changed = []
            else:
                changed = flatten.refresh(gen.flat, scene.objects, reshaped=reshaped)
        rebuilt = changed is None
        if rebuilt:                               # first frame or a new structure: lay it out again
            gen = instanced.generate(scene, self.compiled, reshaped=reshaped)
        regions = (regions(gen) if callable(regions) else regions) or Regions(lists="none")
        slots_changed = rebuilt or self._regions is None or self._regions.lists != regions.lists
        if rebuilt:
            self.compiled = gen.shape_set
            self._assign_slots(gen, regions)
            infl = (inflation(scene, gen) if inflation else None) or {}
            data = gen.pack(scene, infl)
            self._gen, self._data, self._inflation = gen, data, infl
            self._defines = codegen.structure_defines(scene)
            repacked = len(gen.layout.nodes)
        else:
            infl = (inflation(scene, gen) if inflation else None) or {}
            flat_data = data.reshape(-1, 4)
            if infl != self._inflation:
                changed = gen.layout.nodes            # every factor texel holds the inflation
            repacked = 0
            for fn in changed:
                if fn.base >= 0:                      # (a plain union inside a MIN context has no block)
                    flatten.pack_node(flat_data, fn, infl)
                    repacked += 1
            if scene.lights != self._scene.lights:
                lights = pack_lights(scene)
                flat_data[:len(lights)] = lights
            if slots_changed:
                self._assign_slots(gen, regions)
                for c in gen.layout.contexts:
                    instanced.pack_context(flat_data, c)
            self._inflation = infl
        last = self._regions
        fresh = slots_changed
        # the tiles' lists: new with the slots, else updated for moved members and this frame's tiles
        if not regions.use_tiles:
            self._tile_lists = None
        elif fresh or self._tile_lists is None:
            self._tile_lists = lists_mod.TileLists(self._listed_tiles, regions.tiles)
            fresh = True
        else:
            self._tile_lists.update(changed or [], regions.tiles)
        if not regions.cells:
            self._cell_lists = None
        elif fresh or self._cell_lists is None or last.reach != regions.reach:
            self._cell_lists = lists_mod.CellLists(self._listed_cells, regions.reach)
            fresh = True
        elif changed:
            self._cell_lists.update(changed)
        dirty = self._compose_lists(gen, fresh)
        self._scene, self._regions = scene, regions
        return Prepared(gen, data, rebuilt, repacked, (time.perf_counter() - t0) * 1e3,
                        (time.thread_time() - c0) * 1e3, lists=self._lists, lists_changed=dirty is None,
                        lists_dirty=dirty["lists"] if dirty else [],
                        tables_dirty=dirty["tables"] if dirty else {},
                        grew=rebuilt and gen.assignment.grew, tables=dict(self._tables),
                        region_uniforms=self.region_uniforms(), tiles=self.tiles, cells=self.cells)

    def _compose_lists(self, gen: instanced.InstancedScene, fresh: bool):
        """The lists texture (the member list, then room for the tiles' and the cells' lists) and
        the tables (their first entries counted from the texture's start). Returns None when it was
        laid out anew (upload it all), else the rows each update wrote: {"lists": [(r0, r1)],
        "tables": {name: (r0, r1)}}."""
        regions = (("tiles", "uTileTable", self.tiles), ("cells", "uCellTable", self.cells))
        if not fresh and self._lists is not None:
            fits = all(reg is None or (name in self._room and reg.used <= self._room[name][1] and not reg.fresh)
                       for name, _, reg in regions)
            if fits:
                flat = self._lists.reshape(-1)
                out = {"lists": [], "tables": {}}
                for name, tname, reg in regions:
                    if reg is None:
                        continue
                    first, _ = self._room[name]
                    if reg.dirty_entries is not None:
                        e0, e1 = reg.dirty_entries
                        flat[first + e0:first + e1] = reg.entries[e0:e1]
                        out["lists"].append(((first + e0) // DATA_WIDTH, -(-(first + e1) // DATA_WIDTH)))
                        reg.dirty_entries = None
                    if reg.dirty_rows is not None:
                        r0, r1 = reg.dirty_rows
                        tflat = self._tables[tname].reshape(-1, 4)
                        tflat[r0:r1] = reg.table[r0:r1]
                        tflat[r0:r1, 0] += first
                        out["tables"][tname] = (r0 // DATA_WIDTH, -(-r1 // DATA_WIDTH))
                        reg.dirty_rows = None
                return out
        members = gen.layout.member_list
        total = len(members)
        self._room = {}
        for name, _, reg in regions:
            if reg is None:
                continue
            cap = max(2 * reg.used, reg.used + 65536)
            self._room[name] = (total, cap)
            total += cap
        flat = np.zeros(max(1, -(-total // DATA_WIDTH)) * DATA_WIDTH, dtype=np.int32)
        flat[:len(members)] = members
        self._tables = {}
        for name, tname, reg in regions:
            if reg is None:
                continue
            first, _ = self._room[name]
            flat[first:first + reg.used] = reg.entries[:reg.used]
            table = reg.table.copy()
            table[:, 0] += first
            tex = np.zeros((max(1, -(-len(table) // DATA_WIDTH)) * DATA_WIDTH, 4), dtype=np.float32)
            tex[:len(table)] = table
            self._tables[tname] = tex.reshape(-1, DATA_WIDTH, 4)
            reg.dirty_entries = reg.dirty_rows = None
            reg.fresh = False
        self._lists = flat.reshape(-1, DATA_WIDTH)
        return None

    def region_uniforms(self) -> dict:
        out = {}
        for reg in (self.tiles, self.cells):
            if reg is not None:
                out.update(reg.uniforms)
        return out


class NodeCounter:
    """How many nodes a scene holds, in time proportional to what changed since the last count: a
    subtree that is the same object as before (blender/extract.py's reader keeps unchanged ones)
    is counted once."""

    def __init__(self):
        self._memo: dict[int, tuple[object, int]] = {}

    def count(self, objects) -> int:
        total = sum(self._node(n) for n in objects)
        if len(self._memo) > 8 * max(total, 64):      # forget subtrees of long-gone scenes
            self._memo = {}
            total = sum(self._node(n) for n in objects)
        return total

    def depth(self, objects) -> int:
        """The deepest chain of operators (nodes with operands) in the scene, from the same memo."""
        return max((self._memo[id(n)][2] if self._node(n) else 0 for n in objects), default=0)

    def _node(self, node) -> int:
        hit = self._memo.get(id(node))
        if hit is not None and hit[0] is node:
            return hit[1]
        stack, order = [node], []
        while stack:                                 # iterative: deep trees stay off Python's stack
            n = stack.pop()
            h = self._memo.get(id(n))
            if h is not None and h[0] is n:
                continue
            order.append(n)
            stack.extend(n.children)
        for n in reversed(order):
            c = 1 + sum(self._memo[id(k)][1] for k in n.children)
            d = 1 + max(self._memo[id(k)][2] for k in n.children) if n.children else 0
            self._memo[id(n)] = (n, c, d)
        return self._memo[id(node)][1]
