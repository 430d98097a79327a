"""One description for every value a user can set: a node kind's parameters (core/catalog.py),
the tracer's settings (gpu/settings.py), and the scene's render settings, materials, world,
camera and lights (core/scene.py).

A `Field` says a value's type, default, range or choices, unit, meaning (the help of the command
line and Blender's tooltip), label, where the command line offers it and when it applies. Every
consumer derives from it: the preset checks and the animation channels' ranges (core/preset.py),
the settings' validation, the command line's flags (addon/commands/common.py), Blender's properties
(blender/properties.py), and the non-finite and range checks all of them share (`Field.validate`).

A settings record declares its fields with `value(...)` and the `described` decorator, which
fills in each field's name, type and default from the dataclass:

    @described
    @dataclass(frozen=True)
    class RenderSettings:
        spp: int = value(1, "samples per pixel", choices=(1, 4, 16), cli="main")
"""
from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

from .errors import PresetError

#: the largest float32: a finite float64 above it becomes inf in the renderer
FLOAT32_MAX = 3.4028234663852886e38
#: characters a text value (a path, a text block's name) may have
MAX_TEXT = 4096

# (the floats a node's data packs for it: a "str" names a resource, a file, and packs none)
SIZES = {"float": 1, "int": 1, "bool": 1, "str": 0, "vec3": 3, "ivec3": 3, "bvec3": 3, "ivec2": 2}
VECTORS = ("vec3", "ivec3", "bvec3", "ivec2")
BASE = {"float": "float", "vec3": "float", "int": "int", "ivec3": "int", "ivec2": "int", "bool": "bool",
        "bvec3": "bool", "str": "str"}
# a record's annotation (core/scene.py writes `Vec3` for a 3-vector) as a field type
_ANNOTATIONS = {"float": "float", "int": "int", "bool": "bool", "str": "str", "Vec3": "vec3",
                "tuple[int, int]": "ivec2", "tuple[float, float, float]": "vec3"}


@dataclasses.dataclass(frozen=True)
class Applies:
    """When a value takes effect: while the record's field `name` is one of `values` (a camera's lens
    while it is a perspective one, the paper mode's inflation): the Advanced panel shows it only
    while it applies (gpu/methods.MethodEntry.reads_for), the command line's help says so."""
    name: str
    values: tuple


@dataclasses.dataclass(frozen=True)
class Field:
    """One value a user can set."""
    name: str
    type: str                      # float, int, bool, str, vec3, ivec3, bvec3, ivec2
    default: Any
    min: float | None = None
    max: float | None = None
    unit: str = ""                 # "m", "rad", "rad/m", "mm", "%", "1/m", "path" (a file), "color" (linear RGB),
                                   # "" (a count or a ratio)
    description: str = ""          # the command line's help and Blender's tooltip
    label: str = ""                # the name shown in the interface (default: from the name)
    # whether the GLSL reads it (a node parameter packed in the node's data); False: a value read in
    # Python only, as a sampled kind's that choose its grid or a custom kind's Lipschitz bound
    packed: bool = True
    choices: tuple = ()            # the valid values, where they are few
    noun: str = ""                 # for a choice: what the value names ("unknown <noun> 'x'")
    cli: str = ""                  # offered on the command line: "" no, "main", or the name of its group
    applies: Applies | None = None
    hidden: tuple = ()             # choices valid but not offered (the benchmark's own method)

    def __post_init__(self):
        if self.type not in SIZES:
            raise ValueError(f"unknown field type {self.type!r}")

    @property
    def display_name(self) -> str:
        return self.label or self.name.replace("_", " ").title()

    @property
    def size(self) -> int:
        return SIZES[self.type]

    @property
    def is_vector(self) -> bool:
        return self.type in VECTORS

    @property
    def base(self) -> str:
        return BASE[self.type]

    @property
    def offered(self) -> tuple:
        return tuple(c for c in self.choices if c not in self.hidden)

    def range_text(self) -> str:
        """'2 to 8 m', ', at least 0', or '' (the command line's help)."""
        u = self._unit()
        if self.min is not None and self.max is not None:
            return f"{number_text(self.min)} to {number_text(self.max)}{u}"
        if self.min is not None:
            return f"at least {number_text(self.min)}{u}"
        if self.max is not None:
            return f"at most {number_text(self.max)}{u}"
        return ""

    # ---- validation ----------------------------------------------------------------------

    def validate(self, value: Any, where: str, error: type[Exception] = PresetError) -> Any:
        """The value normalised (a tuple for vectors), or `error` naming `where`: one line that says
        what is wrong and what is allowed."""
        if self.is_vector:
            if not isinstance(value, (list, tuple)) or len(value) != self.size:
                what = "[width, height]" if self.type == "ivec2" else f"a list of {self.size} " + (
                    "true/false values" if self.base == "bool" else "numbers")
                raise error(f"{where} must be {what}, got {short(value)}")
            return tuple(self._scalar(v, f"{where}[{i}]", error) for i, v in enumerate(value))
        return self._scalar(value, where, error)

    def _scalar(self, v: Any, where: str, error):
        base = self.base
        if base == "str":
            if not isinstance(v, str) or not v.strip():
                raise error(f"{where} must be a non-empty string, got {short(v)}")
            if self.choices:
                return self._choice(v, where, error)
            if len(v) > MAX_TEXT or any(ord(c) < 32 for c in v):
                raise error(f"{where} must be at most {MAX_TEXT} characters with no control characters")
            return v
        if base == "bool":
            if not isinstance(v, bool):
                raise error(f"{where} must be true or false, got {short(v)}")
            return v
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise error(f"{where} must be a number, got {short(v)}")
        if not math.isfinite(v):
            raise error(f"{where} must be finite, got {v!r}")
        if base == "int":
            if float(v) != int(v):
                raise error(f"{where} must be a whole number, got {v!r}")
            v = int(v)
        else:
            v = float(v)
            if abs(v) > FLOAT32_MAX:
                raise error(f"{where} is {short(v)}, too large for the renderer's 32-bit floats (at most "
                            f"{FLOAT32_MAX:.4g} in size); write a smaller number")
        if self.choices:
            return self._choice(v, where, error)
        # written so that NaN fails too (it cannot reach here, but a range check must not pass it)
        if self.min is not None and not v >= self.min:
            raise error(f"{where} is {short(v)}, below its minimum {number_text(self.min)}{self._unit()}")
        if self.max is not None and not v <= self.max:
            raise error(f"{where} is {short(v)}, above its maximum {number_text(self.max)}{self._unit()}")
        return v

    def _choice(self, v, where, error):
        if v not in self.choices:
            shown = ", ".join(str(c) for c in self.offered)
            named = f"'{v}'" if isinstance(v, str) and len(v) <= 40 else short(v)
            if self.noun:
                raise error(f"{where}: unknown {self.noun} {named} (choose from {shown})")
            raise error(f"{where} is {named}, expected one of {shown}")
        return v

    def _unit(self) -> str:
        return f" {self.unit}" if self.unit and self.unit not in ("path", "color") else ""

    def parse(self, raw: str):
        """The value from text (the benchmark's SETTING=VALUE, a command-line flag): ValueError."""
        if self.base == "bool":
            if raw.lower() not in ("true", "false", "1", "0", "on", "off"):
                raise ValueError(raw)
            return raw.lower() in ("true", "1", "on")
        return {"int": int, "float": float, "str": str}[self.base](raw)

    def as_floats(self, value: Any) -> list[float]:
        if self.size == 0:
            return []
        if self.is_vector:
            return [float(v) for v in value]
        return [float(value)]


def number_text(x) -> str:
    """A value as the help and the messages write it: 4, 0.05, 1e-06, 1000000, True, paper."""
    return f"{x:g}" if isinstance(x, float) else str(x)


def short(v) -> str:
    """A value as a message shows it: JSON, cut to 40 characters."""
    try:
        s = json.dumps(v) if not isinstance(v, float) or math.isfinite(v) else repr(v)
    except (TypeError, ValueError):
        s = repr(v)
    return s if len(s) <= 40 else s[:37] + "..."


# ---- records whose fields are described ---------------------------------------------------------

def value(default, description: str, **kw):
    """A dataclass field that a user sets, with its description (`described` completes it)."""
    factory = isinstance(default, (list, dict, set))
    meta = {"field": (description, kw)}
    if factory:
        return dataclasses.field(default_factory=lambda: default, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def described(cls):
    """Class decorator of a dataclass: `cls.FIELDS`, its described fields by name, in order."""
    out = {}
    for f in dataclasses.fields(cls):
        if "field" not in f.metadata:
            continue
        description, kw = f.metadata["field"]
        kind = kw.pop("type", None) or _ANNOTATIONS.get(str(f.type))
        if kind is None:
            raise TypeError(f"{cls.__name__}.{f.name}: no field type for the annotation {f.type!r}")
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        out[f.name] = Field(f.name, kind, default, description=description, **kw)
    cls.FIELDS = out
    return cls


def applies(field_: Field, record) -> bool:
    """Whether the value takes effect with the record's other values."""
    return field_.applies is None or getattr(record, field_.applies.name) in field_.applies.values


def validate_record(cls, raw: dict, where: str, keys=None, error: type[Exception] = PresetError) -> dict:
    """The described fields of `raw` that `keys` allows (all by default), validated: keyword
    arguments for `cls`."""
    out = {}
    for name, fd in cls.FIELDS.items():
        if name in raw and (keys is None or name in keys):
            out[name] = fd.validate(raw[name], f"{where}.{name}", error)
    return out
