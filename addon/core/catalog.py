"""The node catalog: every SDF node kind described once (parameters, GLSL, numpy twin, bounds).

A kind is one `NodeKind` entry. Everything else is derived from it: preset
validation, the generated GLSL `map()`, Blender's properties, panels and Add menu,
the numpy reference evaluator and the tests.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

from .errors import PresetError
from .fields import FLOAT32_MAX, MAX_TEXT, Field  # noqa: F401  (named by the kinds and presets)

PRIMITIVE = "primitive"     # a leaf shape in its own local space
COMBINE = "combine"         # n-ary: union, subtraction, intersection and smooth forms
DOMAIN = "domain"           # folds or warps space for its operands (repeat, twist, ...)
MODIFIER = "modifier"       # changes the distance of its operands (round, onion, ...)
CATEGORIES = (PRIMITIVE, COMBINE, DOMAIN, MODIFIER)

# What the operands of an operator are to it (NodeKind.operands)
MEMBERS = "members"         # each one a part of a union: union, smooth union, the copies of a repetition
CUTTERS = "cutters"         # the operands after the first cut it away: subtraction, smooth subtraction

# a kind's parameter is a field like every other value a user sets (core/fields.py); a "str"
# parameter names a resource, a file: it is not packed (unit "path": a file path, relative to the
# preset's folder in a preset)
Param = Field


@dataclass(frozen=True)
class NodeKind:
    """Everything the project knows about one kind of node."""

    name: str
    category: str
    label: str
    description: str
    params: tuple[Param, ...]
    glsl: str                       # template: {p} the point, {d} the operand distance, {a} {b}, {name} params
    exact: bool
    weakness: str = ""              # where the field is weak, e.g. "underestimates far away"
    reference: Callable | None = None
    # Lipschitz constant of the node's field given its params and the local bound of its
    # operands ((lo, hi) or None when unbounded); the generated map multiplies by 1/L.
    lipschitz: Callable[[dict, tuple | None], float] | None = None
    # Local axis-aligned bound of a primitive: (lo, hi) 3-tuples, or None when unbounded.
    aabb: Callable[[dict], tuple | None] | None = None
    # Operators: the bound of the node's result from its operands' bounds (numpy (lo, hi)
    # pairs or None), in the node's own frame (domain) or its parent's (combine, modifier).
    bound_op: Callable[[dict, list], tuple | None] | None = None
    # Operators that grow the solid by lowering the field (round, onion, smooth union and
    # subtraction): by how much, in field units. An operand whose field lies below its true
    # distance (step factors, non-uniform scale) grows by more in distance; flatten widens the
    # bound for it.
    bound_grow: Callable[[dict], float] | None = None
    glsl_material: str = ""         # combine kinds: the SdfM form of the operator
    min_children: int = 0
    max_children: int | None = 0
    display: tuple[str, Callable[[dict], float]] = ("PLAIN_AXES", lambda p: 1.0)
    # primitives, domain operators and spatial modifiers evaluate in their own frame;
    # combination operators and pure distance modifiers pass the point through
    has_space: bool = True
    lib: str = "lib/sdf.glsl"
    # Warps (twist, bend) are Lipschitz-bounded only inside the region their operands fill:
    # `warp` gives that region as a cylinder (radius, lo, hi along its axis, margin) from the
    # operands' bound, packed in one texel; outside it the field is the distance to the
    # cylinder (opWarpBound). `warp_axes` orders the frame's axes so the cylinder's is last.
    warp: Callable[[dict, tuple | None], tuple[float, float, float, float]] | None = None
    warp_axes: tuple[int, int, int] = (0, 1, 2)
    # A lower bound on the node's own field over the distance to its bound, outside the bound
    # (<= 1; None: 1, as for exact fields), before the step factor, for operands whose field is
    # the distance (flatten multiplies in the operands' own tightness and the frame's). The
    # operators that lower a field (round, onion, smooth union and subtraction) widen their
    # bound by their growth over it, and culling by a bound relies on it.
    tightness: Callable[[dict, tuple | None], float] | None = None
    # What the operands are to the node: MEMBERS (each one a part of a union), CUTTERS (the ones
    # after the first cut it away) or "" (neither). Culling drops a member or a cutter whose bound
    # misses a region (core/culling.py; "": only the whole node); bounds skip a cutter whose bound
    # lies beyond the cut (codegen, reference); a primitive under an odd number of cuts is
    # subtracted (the pre-pass inflates it the other way round, gpu/methods.py).
    operands: str = ""
    # Combination kinds whose value is the plain union (min) of their operands: emitted as one
    # running minimum, in which bounds skip operands and runs of same-kind primitives become loops
    # (as for the operands of domain and modifier kinds), not as their template folded pairwise.
    plain_union: bool = False
    # Texels of derived data after the parameters (flatten's extra_texel): a warp's cylinder (1),
    # a repetition's cell bound and reach (1) then the bound of the cells beyond (2).
    extra_texels: int = 0
    # Repetitions whose operands may cross their cell: (params, the operands' bound or None) ->
    # (neighbouring cells evaluated per axis, a lower bound on the distance to every cell beyond).
    cell_reach: Callable[[dict, tuple | None], tuple[tuple[int, int, int], float]] | None = None
    # Local axes along which moving the solid changes nothing (the ground plane: x and y).
    invariant_axes: tuple[int, ...] = ()
    # Domain kinds that copy their operands rigidly (repeat, mirror, polar repeat): the copies'
    # transforms in the node's frame, (params, limit) -> list of 4x4 arrays, None when endless,
    # [] when there would be more than `limit`.
    copies: Callable[[dict, int], list | None] | None = None
    # Primitives whose solid under an axis-aligned scale s (3 positive factors) is the same kind
    # with other parameters: (params, s) -> those parameters, or None where s does not allow it (a
    # cylinder scaled unequally across its axis). Flattening takes such a scale out of the frame
    # (core/flatten.py), so the field stays the distance instead of the distance times the smallest
    # factor: a cube scaled to a 9 mm plate is traced as a plate, without a halo of false hits.
    absorb_scale: Callable[[dict, Any], dict | None] | None = None
    # The kind the scaled solid becomes when it is not this one (a sphere scaled unevenly is an
    # ellipsoid: absorb_scale then gives the ellipsoid's parameters).
    absorb_as: str | None = None
    # Kinds whose field falls further below the distance the longer the solid is on one axis than
    # on another (the ellipsoid's estimate, about 2 / ratio of it): params -> that ratio. Flattening
    # refuses one beyond flatten.MAX_SCALE_RATIO, as it does an uneven frame it cannot absorb.
    aspect: Callable[[dict], float] | None = None
    # Warps: the steepest slope (the kind's lipschitz over its operands' bound) at which every tracer
    # still draws what plain sphere tracing does; flattening refuses a steeper one with the largest
    # rate it allows (python -m addon warp-rates measures it: docs/warp_rates.md).
    max_slope: float | None = None
    # Sampled kinds (a mesh, an OpenVDB level set): params -> the core.grids.DistanceGrid they sample,
    # and the values flattening derives from it (its box, its place in the scene's grid atlas), packed
    # and read like parameters but never set by a user.
    grid: Callable[[dict], Any] | None = None
    derived: tuple[Param, ...] = ()
    # In Blender, the node may name a mesh object whose evaluated geometry (in its own coordinates,
    # placed by the node's empty) is what it samples, in place of its file.
    takes_mesh_object: bool = False
    # The custom GLSL kind: params -> its parsed function (core/customglsl.CustomFunction), whose
    # parameters name the node's value slots (a preset names them so) and give their defaults.
    custom: Callable[[dict], Any] | None = None
    # Whether the node's field is continuous (it then stays 1-Lipschitz with its step factor). A
    # terrain returns a cheap bound above its highest peak, a warp the distance to its cylinder outside
    # it: both jump. The soft shadows' estimate guards against a field that grows faster than its
    # step only where some node's field is not continuous (shaders/lib/shadow.glsl).
    continuous: bool = True

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    @property
    def packed_params(self) -> tuple[Param, ...]:
        """What the data holds per node: the numeric parameters, then the derived values."""
        return tuple(p for p in self.params if p.size and p.packed) + self.derived

    def param(self, name: str) -> Param:
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(name)

    @property
    def has_twin(self) -> bool:
        """Whether `reference` is the numpy twin of the kind's GLSL (a custom node's code runs only in
        GLSL: its reference is its box's distance)."""
        return self.custom is None

    @property
    def cuts(self) -> bool:
        """The operands after the first cut it away (subtraction, smooth subtraction)."""
        return self.operands == CUTTERS

    def defaults(self) -> dict[str, Any]:
        return {p.name: p.default for p in self.params}

    def validate_params(self, params: dict, where: str) -> dict[str, Any]:
        if not isinstance(params, dict):
            raise PresetError(f"{where}: 'params' must be an object, got {params!r}")
        fn = self.custom_function(params, where)
        if fn is not None:                       # the function's names for its value slots
            params = {fn.aliases.get(k, k): v for k, v in params.items()}
        unknown = sorted(set(params) - set(self.param_names))
        if unknown:
            raise PresetError(
                f"{where}: unknown parameter {unknown[0]!r} for kind '{self.name}' "
                f"(known: {', '.join(self.param_names) or 'none'})")
        out = self.defaults()
        if fn is not None:
            out.update(dict(fn.defaults))
        for p in self.params:
            if p.name in params:
                out[p.name] = p.validate(params[p.name], f"{where}: '{p.name}'")
        return out

    def custom_function(self, params: dict, where: str = ""):
        """A custom kind's parsed function for these params (None for other kinds), or one
        PresetError naming `where`."""
        if self.custom is None:
            return None
        file = params.get("file", self.param("file").default)
        if not isinstance(file, str) or not file.strip():
            return None                          # (the file's own check says what is wrong)
        from .errors import SDFError
        try:
            return self.custom({"file": file})
        except PresetError:
            raise
        except SDFError as e:
            raise PresetError(f"{where}: {e}" if where else str(e)) from None

    def own_tightness(self, params: dict, operand_aabb: tuple | None = None) -> float:
        if self.tightness is None:
            return 1.0
        return float(min(1.0, max(self.tightness(params, operand_aabb), 0.0)))

    def step_factor(self, params: dict, operand_aabb: tuple | None = None) -> float:
        if self.lipschitz is None:
            return 1.0
        lip = float(self.lipschitz(params, operand_aabb))
        return 1.0 / max(lip, 1.0)


_KINDS: dict[str, NodeKind] = {}
_loaded = False


def register(kind: NodeKind) -> NodeKind:
    if kind.name in _KINDS:
        raise ValueError(f"node kind {kind.name!r} registered twice")
    if kind.category not in CATEGORIES:
        raise ValueError(f"unknown category {kind.category!r}")
    _KINDS[kind.name] = kind
    return kind


def _ensure_loaded():
    # a flag, not emptiness: importing one kind module directly must not hide the others
    global _loaded
    if not _loaded:
        _loaded = True
        from .kinds import operators, primitives, procedural, sampled, custom  # noqa: F401  (registers the kinds)


def get(name: str, where: str = "") -> NodeKind:
    _ensure_loaded()
    try:
        return _KINDS[name]
    except KeyError:
        prefix = f"{where}: " if where else ""
        raise PresetError(f"{prefix}unknown kind {name!r} (known kinds: {', '.join(sorted(_KINDS))})") from None


def kinds(category: str | None = None) -> list[NodeKind]:
    _ensure_loaded()
    return [k for k in _KINDS.values() if category is None or k.category == category]


def names(category: str | None = None) -> list[str]:
    return [k.name for k in kinds(category)]
