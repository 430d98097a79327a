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

from . import codegen, culling, flatten
from .lights import pack_lights
from .scene import Scene


@dataclass
class Prepared:
    gen: codegen.GeneratedScene
    data: np.ndarray            # (rows, DATA_WIDTH, 4) float32, as GeneratedScene.pack writes it
    rebuilt: bool               # flattened and generated again
    repacked: int               # nodes whose data was written (all of them after a rebuild)
    ms: float                   # time spent here (CPU, before any GL work)


class SceneCache:
    """One renderer's last scene, its generated code and data, brought up to date frame by frame."""

    def __init__(self):
        self._scene: Scene | None = None
        self._gen: codegen.GeneratedScene | None = None
        self._data: np.ndarray | None = None
        self._key = None
        self._inflation: dict[int, float] | None = None
        self._defines: dict | None = None

    def prepare(self, scene: Scene, bounds: bool = False, general_frames: frozenset[str] = frozenset(),
                inflation: Callable[[Scene, codegen.GeneratedScene], dict | None] | None = None) -> Prepared:
        t0 = time.perf_counter()
        key = (bounds,)
        gen, data = self._gen, self._data
        changed = None
        defines = codegen.structure_defines(scene)
        if gen is not None and key == self._key and defines == self._defines:
            if scene.objects is self._scene.objects:
                changed = []
            else:
                changed = flatten.refresh(gen.flat, scene.objects, general_frames)
        if changed is None:                       # first frame or a new structure
            gen = codegen.generate(scene, bounds=bounds, general_frames=general_frames)
            infl = (inflation(scene, gen) if inflation else None) or {}
            data = gen.pack(scene, infl)
            self._gen, self._data, self._key, self._inflation, self._defines = gen, data, key, infl, defines
            self._scene = scene
            return Prepared(gen, data, True, len(gen.flat.nodes), (time.perf_counter() - t0) * 1e3)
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
        if gen.cull is not None and gen.cull.slots and changed:
            boxes = culling.pack_boxes(gen.flat, gen.cull)
            flat_data[gen.cull_base:gen.cull_base + len(boxes)] = boxes
        self._scene, self._inflation = scene, infl
        return Prepared(gen, data, False, len(changed), (time.perf_counter() - t0) * 1e3)
