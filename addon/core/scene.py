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

import math

from . import catalog
from .constants import LightType
from .fields import Applies, described, value
from .mathutil import trs_matrix

Vec3 = tuple[float, float, float]


def f32(v: float) -> float:
    """Round to the nearest float32, as Blender stores every float property."""
    return float(np.float32(v))


def f32v(v) -> tuple[float, ...]:
    return tuple(f32(x) for x in v)


def f32_value(v):
    if isinstance(v, bool) or isinstance(v, int) or v is None or isinstance(v, str):
        return v
    if isinstance(v, float):
        return f32(v)
    if isinstance(v, (tuple, list)):
        return tuple(f32_value(x) for x in v)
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
            r = f32_value(v)
            if r is not v:
                object.__setattr__(self, name, r)


#: the largest scale a transform may have on an axis (and its negative the smallest)
MAX_SCALE = 1e6


@described
@dataclass(frozen=True)
class Transform(_Float32Fields):
    location: Vec3 = value((0.0, 0.0, 0.0), "position relative to the parent", unit="m")
    rotation_euler: Vec3 = value((0.0, 0.0, 0.0), "rotation, Euler XYZ", unit="rad")
    scale: Vec3 = value((1.0, 1.0, 1.0), "scale per axis", min=-MAX_SCALE, max=MAX_SCALE)
    # Set only when the transform cannot be written as location/rotation/scale (a
    # sheared child of a rotated, non-uniformly scaled parent in Blender): row-major 4x4.
    matrix_override: tuple[float, ...] | None = None
    _exact_fields = ("matrix_override",)

    def matrix(self) -> np.ndarray:
        return _matrix(self.location, self.rotation_euler, self.scale, self.matrix_override)


@described
@dataclass(frozen=True)
class Material(_Float32Fields):
    color: Vec3 = value((0.8, 0.8, 0.8), "base colour of the surface (linear)", min=0.0, max=1.0, unit="color",
                        label="Color")
    roughness: float = value(0.5, "0: a sharp highlight, 1: none (diffuse)", min=0.0, max=1.0)
    checker_color: Vec3 = value((0.1, 0.1, 0.1), "colour of every other checker square", min=0.0, max=1.0,
                                unit="color", label="Checker Color")
    checker_size: float = value(0.0, "size of a checker square in the node's local space; 0 turns it off",
                                min=0.0, max=1e4, unit="m")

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
        object.__setattr__(self, "params", tuple((k, f32_value(v)) for k, v in self.params))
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


_PERSP, _ORTHO = Applies("type", ("PERSP",)), Applies("type", ("ORTHO",))


@described
@dataclass(frozen=True)
class Camera(_Float32Fields):
    location: Vec3 = value((0.0, -6.0, 1.0), "the camera's position", unit="m")
    rotation_euler: Vec3 = value((1.4, 0.0, 0.0), "the camera's rotation, Euler XYZ (it looks down its -Z)",
                                 unit="rad")
    type: str = value("PERSP", "perspective or orthographic", choices=("PERSP", "ORTHO"))
    lens: float = value(50.0, "focal length", min=1.0, max=5000.0, unit="mm", applies=_PERSP)
    ortho_scale: float = value(6.0, "the view's width across the fitted axis", min=1e-6, max=1e6, unit="m",
                               applies=_ORTHO)
    sensor_width: float = value(36.0, "sensor width", min=1.0, max=100.0, unit="mm")
    sensor_height: float = value(24.0, "sensor height", min=1.0, max=100.0, unit="mm")
    sensor_fit: str = value("AUTO", "which sensor side the frame fits", choices=("AUTO", "HORIZONTAL", "VERTICAL"))
    shift_x: float = value(0.0, "horizontal lens shift, in frame widths", min=-10.0, max=10.0)
    shift_y: float = value(0.0, "vertical lens shift, in frame widths", min=-10.0, max=10.0)
    clip_start: float = value(0.1, "nearest distance traced", min=1e-6, max=1e6, unit="m")
    clip_end: float = value(100.0, "farthest distance traced", min=1e-6, max=1e8, unit="m")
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


def _light_types(name: str) -> Applies | None:
    """The light types a field is read for (LIGHT_FIELDS), or None for every type."""
    types = tuple(t for t, names in LIGHT_FIELDS.items() if name in names)
    return None if name in LIGHT_COMMON or len(types) == len(LIGHT_FIELDS) else Applies("type", types)


@described
@dataclass(frozen=True)
class Light(_Float32Fields):
    type: str = value("SUN", "the kind of light", choices=LIGHT_TYPES)
    name: str = "Light"
    location: Vec3 = value((0.0, 0.0, 5.0), "the light's position", unit="m", applies=_light_types("location"))
    rotation_euler: Vec3 = value((0.0, 0.0, 0.0), "the light's rotation (it points down its -Z)", unit="rad",
                                 applies=_light_types("rotation_euler"))
    color: Vec3 = value((1.0, 1.0, 1.0), "colour, linear", min=0.0, max=1e4)
    energy: float = value(3.0, "a sun's strength in W/m^2, the others' power in watts", min=0.0, max=1e9)
    angle: float = value(0.05, "the sun's angular diameter", min=0.0, max=math.pi, unit="rad",
                         applies=_light_types("angle"))
    radius: float = value(0.1, "soft size", min=0.0, max=1e4, unit="m", applies=_light_types("radius"))
    spot_size: float = value(0.785398, "the spot's full cone angle", min=math.radians(1.0), max=math.pi, unit="rad",
                             applies=_light_types("spot_size"))
    spot_blend: float = value(0.15, "the spot's soft edge", min=0.0, max=1.0, applies=_light_types("spot_blend"))
    size: float = value(1.0, "the area's side (or diameter)", min=0.0, max=1e4, unit="m",
                        applies=_light_types("size"))
    size_y: float = value(1.0, "the area's other side, for a rectangle or an ellipse", min=0.0, max=1e4, unit="m",
                          applies=_light_types("size_y"))
    shape: str = value("SQUARE", "the area's shape", choices=("SQUARE", "RECTANGLE", "DISK", "ELLIPSE"),
                       applies=_light_types("shape"))
    cast_shadows: bool = value(True, "whether the light casts shadows")
    matrix_override: tuple[float, ...] | None = None
    _exact_fields = ("matrix_override",)

    def matrix(self) -> np.ndarray:
        return _matrix(self.location, self.rotation_euler, (1.0, 1.0, 1.0), self.matrix_override)

    def direction(self) -> np.ndarray:
        """The light's local -Z axis in world space (where a sun, spot or area light points)."""
        d = -self.matrix()[:3, 2]
        return d / max(np.linalg.norm(d), 1e-30)


@described
@dataclass(frozen=True)
class World(_Float32Fields):
    color: Vec3 = value((0.05, 0.05, 0.05), "background and sky light, linear", min=0.0, max=1e4)
    strength: float = value(1.0, "the background's brightness", min=0.0, max=1e4)


#: the sample counts per pixel a frame may take: a square grid of 1, 2x2 or 4x4
SPP_CHOICES = (1, 4, 16)
#: pixels a frame may have on a side
MAX_RESOLUTION = 16384
#: the frames a scene's range may reach (Blender's limit)
MAX_FRAME = 1048574


@described
@dataclass(frozen=True)
class RenderSettings(_Float32Fields):
    resolution: tuple[int, int] = value((640, 360), "width and height in pixels", min=1, max=MAX_RESOLUTION)
    resolution_percentage: int = value(100, "the frame's size relative to the resolution", min=1, max=1000,
                                       unit="%")
    spp: int = value(1, "samples per pixel (a square grid in each pixel)", choices=SPP_CHOICES, cli="main",
                     label="Samples")
    shadows: bool = value(True, "soft shadows from every light that casts them", cli="main")
    ambient_occlusion: bool = value(False, "darken creases and contact points", cli="main")
    fog_density: float = value(0.0, "exponential fog per metre; 0 turns it off", min=0.0, max=100.0, unit="1/m",
                               cli="main")
    frame_start: int = value(1, "the scene's first frame", min=-MAX_FRAME, max=MAX_FRAME)
    frame_end: int = value(250, "the scene's last frame", min=-MAX_FRAME, max=MAX_FRAME)

    @property
    def default_range(self) -> bool:
        """Whether the frame range is the default one (Blender's, 1 to 250): a still's, not saved."""
        fields_ = type(self).FIELDS
        return (self.frame_start, self.frame_end) == (fields_["frame_start"].default, fields_["frame_end"].default)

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
