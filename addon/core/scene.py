"""The scene model: immutable dataclasses for nodes, camera, lights, world and render settings.

Transforms follow Blender: right-handed, Z up, metres; Euler XYZ in radians; a node's
transform is relative to its parent. Values are stored at Blender's precision (float32
rounded) so that a scene built from a preset and one extracted from Blender agree bit
for bit.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Iterator

import numpy as np

from . import catalog
from .constants import LightType
from .mathutil import trs_matrix

Vec3 = tuple[float, float, float]


def f32(v: float) -> float:
    """Round to the nearest float32, as Blender stores every float property."""
    return float(np.float32(v))


def f32v(v) -> tuple[float, ...]:
    return tuple(f32(x) for x in v)


def _f32_value(v):
    if isinstance(v, bool) or isinstance(v, int) or v is None or isinstance(v, str):
        return v
    if isinstance(v, float):
        return f32(v)
    if isinstance(v, (tuple, list)):
        return tuple(_f32_value(x) for x in v)
    return v


def _matrix(location, rotation_euler, scale, override) -> np.ndarray:
    """An object's 4x4 matrix: the override (row-major) where set, else from location, rotation and scale."""
    if override is not None:
        return np.array(override, dtype=np.float64).reshape(4, 4)
    return trs_matrix(location, rotation_euler, scale)


class _Float32Fields:
    """Dataclass mixin: every float field is stored rounded to float32, as Blender would."""

    _exact_fields: tuple[str, ...] = ()

    def __post_init__(self):
        for name in self.__dataclass_fields__:
            if name in self._exact_fields:
                continue
            v = getattr(self, name)
            r = _f32_value(v)
            if r is not v:
                object.__setattr__(self, name, r)


@dataclass(frozen=True)
class Transform(_Float32Fields):
    location: Vec3 = (0.0, 0.0, 0.0)
    rotation_euler: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    # Set only when the transform cannot be written as location/rotation/scale (a
    # sheared child of a rotated, non-uniformly scaled parent in Blender): row-major 4x4.
    matrix_override: tuple[float, ...] | None = None
    _exact_fields = ("matrix_override",)

    def matrix(self) -> np.ndarray:
        return _matrix(self.location, self.rotation_euler, self.scale, self.matrix_override)


@dataclass(frozen=True)
class Material(_Float32Fields):
    color: Vec3 = (0.8, 0.8, 0.8)
    roughness: float = 0.5
    checker_color: Vec3 = (0.1, 0.1, 0.1)
    checker_size: float = 0.0      # metres per checker square in the node's local space; 0: off

    @property
    def has_checker(self) -> bool:
        return self.checker_size > 0.0


@dataclass(frozen=True)
class Node:
    """One SDF node: a primitive, or an operator whose children are its operands in order."""

    name: str
    kind: str
    params: tuple[tuple[str, Any], ...] = ()
    transform: Transform = field(default_factory=Transform)
    material: Material = field(default_factory=Material)
    children: tuple["Node", ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "params", tuple((k, _f32_value(v)) for k, v in self.params))
        object.__setattr__(self, "children", tuple(self.children))

    @property
    def spec(self) -> catalog.NodeKind:
        return catalog.get(self.kind)

    @property
    def param_dict(self) -> dict[str, Any]:
        return dict(self.params)

    def param(self, name: str) -> Any:
        return self.param_dict[name]

    def walk(self) -> Iterator["Node"]:
        yield self
        for c in self.children:
            yield from c.walk()

    def with_params(self, **changes) -> "Node":
        d = self.param_dict
        d.update(changes)
        return replace(self, params=tuple((k, d[k]) for k in self.spec.param_names))


def make_node(name: str, kind: str, params: dict | None = None, *, location=(0, 0, 0),
              rotation_euler=(0, 0, 0), scale=(1, 1, 1), material: Material | None = None,
              children=()) -> Node:
    """Build a validated node from plain values (used by tests, presets and scripts)."""
    spec = catalog.get(kind)
    full = spec.validate_params(params or {}, f"node '{name}'")
    return Node(name=name, kind=kind, params=tuple((p.name, full[p.name]) for p in spec.params),
                transform=Transform(tuple(location), tuple(rotation_euler), tuple(scale)),
                material=material or Material(), children=tuple(children))


@dataclass(frozen=True)
class Camera(_Float32Fields):
    location: Vec3 = (0.0, -6.0, 1.0)
    rotation_euler: Vec3 = (1.4, 0.0, 0.0)
    type: str = "PERSP"            # PERSP or ORTHO
    lens: float = 50.0             # mm
    ortho_scale: float = 6.0       # metres across the fitted axis
    sensor_width: float = 36.0     # mm
    sensor_height: float = 24.0    # mm
    sensor_fit: str = "AUTO"       # AUTO, HORIZONTAL, VERTICAL
    shift_x: float = 0.0
    shift_y: float = 0.0
    clip_start: float = 0.1
    clip_end: float = 100.0
    matrix_override: tuple[float, ...] | None = None
    # a 3D viewport's own projection (core/viewcam.py): the frame's extent (xmin, xmax, ymin, ymax)
    # on the plane at unit distance (PERSP) or in metres (ORTHO), in place of lens, sensor and shift
    frustum: tuple[float, float, float, float] | None = None
    _exact_fields = ("matrix_override", "frustum")

    def matrix(self) -> np.ndarray:
        return _matrix(self.location, self.rotation_euler, (1.0, 1.0, 1.0), self.matrix_override)


LIGHT_TYPES = tuple(t.name for t in LightType)
# The fields of a Light that every type uses, and those each type uses besides (the others keep
# their defaults): what a preset stores (addon/core/preset.py) and what is read from and written to
# Blender's light (addon/blender/extract.py, build.py), in this order.
LIGHT_COMMON = ("color", "energy", "cast_shadows")
LIGHT_FIELDS = {
    "SUN": ("rotation_euler", "angle"),
    "POINT": ("location", "radius"),
    "SPOT": ("location", "rotation_euler", "radius", "spot_size", "spot_blend"),
    "AREA": ("location", "rotation_euler", "size", "size_y", "shape"),
}


@dataclass(frozen=True)
class Light(_Float32Fields):
    type: str = "SUN"
    name: str = "Light"
    location: Vec3 = (0.0, 0.0, 5.0)
    rotation_euler: Vec3 = (0.0, 0.0, 0.0)
    color: Vec3 = (1.0, 1.0, 1.0)
    energy: float = 3.0            # SUN: W/m^2 (Blender's strength); others: watts
    angle: float = 0.05            # SUN: angular diameter, radians
    radius: float = 0.1            # POINT, SPOT: soft size, metres
    spot_size: float = 0.785398    # SPOT: full cone angle, radians
    spot_blend: float = 0.15       # SPOT
    size: float = 1.0              # AREA: side (or diameter), metres
    size_y: float = 1.0            # AREA with RECTANGLE or ELLIPSE shape
    shape: str = "SQUARE"          # AREA: SQUARE, RECTANGLE, DISK, ELLIPSE
    cast_shadows: bool = True
    matrix_override: tuple[float, ...] | None = None
    _exact_fields = ("matrix_override",)

    def matrix(self) -> np.ndarray:
        return _matrix(self.location, self.rotation_euler, (1.0, 1.0, 1.0), self.matrix_override)

    def direction(self) -> np.ndarray:
        """The light's local -Z axis in world space (where a sun, spot or area light points)."""
        d = -self.matrix()[:3, 2]
        return d / max(np.linalg.norm(d), 1e-30)


@dataclass(frozen=True)
class World(_Float32Fields):
    color: Vec3 = (0.05, 0.05, 0.05)   # background and sky light, linear
    strength: float = 1.0


@dataclass(frozen=True)
class RenderSettings(_Float32Fields):
    resolution: tuple[int, int] = (640, 360)
    resolution_percentage: int = 100
    spp: int = 1                       # samples per pixel: 1, 4 or 16
    shadows: bool = True
    ambient_occlusion: bool = False
    fog_density: float = 0.0           # 1/m; 0 disables fog
    frame_start: int = 1               # the scene's frame range (Blender's defaults)
    frame_end: int = 250

    @property
    def size(self) -> tuple[int, int]:
        w, h = self.resolution
        pct = self.resolution_percentage
        return max(1, w * pct // 100), max(1, h * pct // 100)


@dataclass(frozen=True)
class Scene:
    name: str = "Untitled"
    camera: Camera = field(default_factory=Camera)
    lights: tuple[Light, ...] = ()
    world: World = field(default_factory=World)
    render: RenderSettings = field(default_factory=RenderSettings)
    objects: tuple[Node, ...] = ()      # root nodes, implicitly unioned
    animation: tuple = ()               # core/animation.py Tracks: a preset's keyframes (none once posed)

    def walk(self) -> Iterator[Node]:
        for n in self.objects:
            yield from n.walk()

    @property
    def node_count(self) -> int:
        return sum(1 for _ in self.walk())

    def with_render(self, **changes) -> "Scene":
        return replace(self, render=replace(self.render, **changes))
