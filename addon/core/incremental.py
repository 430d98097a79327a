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
from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import codegen, culling, flatten, instanced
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
                cull: bool = True) -> Prepared:
        """`cull`: whether this frame reads the culling boxes (they are packed only then)."""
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
                changed = flatten.refresh(gen.flat, scene.objects, general_frames)
        if changed is None:                       # first frame or a new structure
            gen = codegen.generate(scene, bounds=bounds, general_frames=general_frames)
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


class InstancedCache:
    """One renderer's last instanced scene. A change of values re-packs what changed, as SceneCache
    does; a change of structure (an object added, deleted, reordered, hidden, of another kind) lays
    the scene out again, in the shapes already compiled wherever they cover it, so that only a
    shape the program has no code for compiles (core/instanced.py)."""

    def __init__(self):
        self.compiled: instanced.ShapeSet | None = None
        self._scene: Scene | None = None
        self._gen: instanced.InstancedScene | None = None
        self._data: np.ndarray | None = None
        self._lists: np.ndarray | None = None
        self._inflation: dict | None = None
        self._defines: dict | None = None

    def forget(self) -> None:
        """Lay out the next scene from scratch, with its own shapes only."""
        self.__init__()

    def prepare(self, scene: Scene, inflation: Callable[[Scene, instanced.InstancedScene], dict | None] | None = None
                ) -> Prepared:
        t0, c0 = time.perf_counter(), time.thread_time()
        gen, data = self._gen, self._data
        changed = None
        defines = codegen.structure_defines(scene, checker=bool(self._defines["CHECKER"])) \
            if self._defines is not None else None
        if gen is not None and defines == self._defines:
            if scene.objects is self._scene.objects:
                changed = []
            else:
                changed = flatten.refresh(gen.flat, scene.objects)
        if changed is None:                       # first frame or a new structure: lay it out again
            gen = instanced.generate(scene, self.compiled)
            self.compiled = gen.shape_set
            infl = (inflation(scene, gen) if inflation else None) or {}
            data = gen.pack(scene, infl)
            self._lists = gen.member_lists()
            self._gen, self._data, self._inflation = gen, data, infl
            self._defines = codegen.structure_defines(scene)
            self._scene = scene
            return Prepared(gen, data, True, len(gen.layout.nodes), (time.perf_counter() - t0) * 1e3,
                            (time.thread_time() - c0) * 1e3, lists=self._lists, lists_changed=True,
                            grew=gen.assignment.grew)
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
        self._scene, self._inflation = scene, infl
        return Prepared(gen, data, False, repacked, (time.perf_counter() - t0) * 1e3,
                        (time.thread_time() - c0) * 1e3, lists=self._lists, lists_changed=False)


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
            self._memo[id(n)] = (n, c)
        return self._memo[id(node)][1]
