"""Keyframed animation in a preset, and the scene posed at a frame.

A preset's object, camera or light may carry `"animation"`: for each channel (a property that
animates), its keys and how to go from one to the next, as Blender's F-curves do:

    "animation": {"location": {"keys": [[1, [0, 0, 1]], [24, [2, 0, 1]]], "interpolation": "LINEAR"},
                  "params.radius": {"keys": [[1, 1.0], [24, 1.5]]}}

Building the preset in Blender makes one F-curve per component with these keys (blender/build.py);
Blender then evaluates them at every frame, with drivers and everything else a .blend may add.
Without Blender (`render --no-blender`) `pose` evaluates CONSTANT and LINEAR keys here exactly as
Blender does (float32, `change * time / duration + begin`, constant before the first key and after
the last: tests/blender/test_animation_bpy.py checks every component bit for bit); BEZIER keys,
Blender's default, need Blender's handles and are refused with a line that says so.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import PresetError

INTERPOLATIONS = ("CONSTANT", "LINEAR", "BEZIER")
DEFAULT_INTERPOLATION = "BEZIER"        # Blender's default for new keys

# what animates: target -> channel -> (value kind, Blender data path relative to the object, or to
# its data with the "data." prefix); "params.*" of objects are their kind's float and vec3 parameters
CHANNELS: dict[str, dict[str, tuple[str, str]]] = {
    "object": {"location": ("vec3", "location"), "rotation_euler": ("vec3", "rotation_euler"),
               "scale": ("vec3", "scale"), "material.color": ("vec3", "sdf.color"),
               "material.roughness": ("float", "sdf.roughness")},
    "camera": {"location": ("vec3", "location"), "rotation_euler": ("vec3", "rotation_euler"),
               "lens": ("float", "data.lens")},
    "light": {"location": ("vec3", "location"), "rotation_euler": ("vec3", "rotation_euler"),
              "color": ("vec3", "data.color"), "energy": ("float", "data.energy")},
}


def channels(target: str, kind: str = "") -> dict[str, str]:
    """What animates on a target: channel -> value kind ("vec3" or "float"); an object's also
    its node kind's float and vec3 parameters as `params.NAME`."""
    out = {path: vkind for path, (vkind, _rna) in CHANNELS[target].items()}
    if target == "object" and kind:
        from . import catalog
        out.update({f"params.{p.name}": p.type for p in catalog.get(kind).params if p.type in ("float", "vec3")})
    return out


@dataclass(frozen=True)
class Track:
    """One animated channel: `target` ("object", "camera" or "light") and its `name` (the
    object's or light's; "" for the camera), the channel `path` as the preset writes it, the keys
    (frame, value) in frame order with values rounded to float32 as Blender stores them."""
    target: str
    name: str
    path: str
    keys: tuple[tuple[float, Any], ...]
    interpolation: str = DEFAULT_INTERPOLATION
    where: str = dataclasses.field(default="", compare=False)   # for messages: objects[0] 'Ball'.animation.location

    @property
    def size(self) -> int:
        v = self.keys[0][1]
        return len(v) if isinstance(v, tuple) else 1

    def component(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Frames and values of component i (one Blender F-curve), float32."""
        frames = np.array([k[0] for k in self.keys], np.float32)
        values = np.array([(k[1][i] if isinstance(k[1], tuple) else k[1]) for k in self.keys], np.float32)
        return frames, values

    def value_at(self, frame: float):
        """The channel's value at `frame`, as Blender evaluates it (CONSTANT and LINEAR)."""
        if self.interpolation == "BEZIER" and len(self.keys) > 1:
            raise PresetError(f"{self.where}: BEZIER keys are evaluated by Blender's F-curves; render through "
                              f"Blender (drop --no-blender), or give this channel \"interpolation\": \"LINEAR\"")
        out = tuple(float(_evaluate(*self.component(i), self.interpolation, frame)) for i in range(self.size))
        return out if isinstance(self.keys[0][1], tuple) else out[0]


def _evaluate(frames: np.ndarray, values: np.ndarray, interpolation: str, frame: float) -> np.float32:
    """Blender's fcurve_eval_keyframes for CONSTANT and LINEAR keys, in float32."""
    t = np.float32(frame)
    if t <= frames[0]:
        return values[0]
    if t >= frames[-1]:
        return values[-1]
    a = int(np.searchsorted(frames, t, side="right"))     # frames[a - 1] <= t < frames[a]
    f0, f1, v0, v1 = frames[a - 1], frames[a], values[a - 1], values[a]
    if t == f0 or interpolation == "CONSTANT":
        return v0
    change, duration, time = np.float32(v1 - v0), np.float32(f1 - f0), np.float32(t - f0)
    return np.float32(np.float32(change * time) / duration + v0)


def pose(scene, frame: float):
    """The scene as it is at `frame`: every track's value written into its object, camera or
    light. The result is a still (no animation of its own)."""
    if not scene.animation:
        return scene
    objects: dict[str, dict[str, Any]] = {}
    camera: dict[str, Any] = {}
    lights: dict[str, dict[str, Any]] = {}
    for tr in scene.animation:
        value = tr.value_at(frame)
        if tr.target == "object":
            objects.setdefault(tr.name, {})[tr.path] = value
        elif tr.target == "camera":
            camera[tr.path] = value
        else:
            lights.setdefault(tr.name, {})[tr.path] = value
    roots = tuple(_pose_node(n, objects) for n in scene.objects)
    cam = dataclasses.replace(scene.camera, **camera) if camera else scene.camera
    lits = tuple(dataclasses.replace(li, **lights[li.name]) if li.name in lights else li for li in scene.lights)
    return dataclasses.replace(scene, objects=roots, camera=cam, lights=lits, animation=())


def _pose_node(node, objects: dict):
    kids = tuple(_pose_node(c, objects) for c in node.children)
    changes = objects.get(node.name)
    if not changes and all(a is b for a, b in zip(kids, node.children)):
        return node
    params, transform, material = dict(node.params), {}, {}
    for path, value in (changes or {}).items():
        head, _, tail = path.partition(".")
        if head == "params":
            params[tail] = value
        elif head == "material":
            material[tail] = value
        else:
            transform[path] = value
    return dataclasses.replace(
        node, params=tuple((k, params[k]) for k, _ in node.params),
        transform=dataclasses.replace(node.transform, **transform) if transform else node.transform,
        material=dataclasses.replace(node.material, **material) if material else node.material,
        children=kids)
