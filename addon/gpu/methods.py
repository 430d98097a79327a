"""The tracing methods as graphs of passes: a method differs in its passes, not in a copy of the renderer.

Every method is one `MethodEntry` of `CATALOG` (at the end): its name, label and tooltip, its
colour in the plots, its role (the ground truth, the shipped method, a published baseline, or a
benchmark instrument), the settings it reads, and the builder of its pass graph. Everything else
is derived from it: the settings' choices (gpu/settings.py), the command line's --method, Blender's
method menu and the Advanced panel, the plots' colours, the stress suite's methods.

- sphere: sphere tracing from the camera, the ground truth.
- skipping: the paper's method. A low-resolution pre-pass gives every full-resolution ray
  (and shadow ray) a head start, through inflated SDFs with early termination (mode
  "paper") or a cone test that never passes a surface (mode "conservative").
"""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

from ..core import reference
from ..core.camera import camera_frame
from ..core.catalog import PRIMITIVE
from ..core.constants import CONE_MARGIN, MAX_PREPASS_SHADOW_LIGHTS, PIXEL_HALF_DIAGONAL, HeadStartMode
from ..core.errors import RenderError
from ..core.fields import applies
from .passes import Counter, FrameInfo, Method, Output, Pass

if TYPE_CHECKING:          # settings.py takes its method names from CATALOG: no import at run time
    from .settings import TraceSettings

SHADOW_TARGETS = MAX_PREPASS_SHADOW_LIGHTS     # the pre-pass's shadow outputs: one per light it traces


TRACE_FILES = {"sphere": "trace/sphere.glsl", "relaxed": "trace/relaxed.glsl", "enhanced": "trace/enhanced.glsl"}
#: what each full-pass tracer reads of the settings beyond the hit threshold and the step limit
_TRACE_UNIFORMS = {
    "trace/sphere.glsl": lambda s: {},
    "trace/relaxed.glsl": lambda s: {"uRelaxB": s.relax_b, "uOmegaMax": s.omega_max},
    "trace/enhanced.glsl": lambda s: {"uOmega": s.omega},
}


def _trace_uniforms(s: TraceSettings, trace: str) -> dict:
    return {"uHitEps": s.hit_eps, "uMaxSteps": s.max_steps, "uHitEpsShade": max(s.hit_eps, 0.05),
            **_TRACE_UNIFORMS[trace](s)}


def prepass_shadow_lights(s: TraceSettings, scene_defines: dict) -> int:
    if not (s.shadow_prepass == "on" and scene_defines.get("SHADOWS")):
        return 0
    return min(int(scene_defines.get("NUM_LIGHTS", 0)), MAX_PREPASS_SHADOW_LIGHTS)


CULL_TILE = 4        # pixels per side of a culling tile: a 4 x 4 block is one pair of llvmpipe's 8-lane groups


def cull_pass() -> Pass:
    """Per tile, the slots of the scene its primary rays can reach (enabled with `cull`)."""
    return Pass(name="cull", fragment="passes/cull.frag",
                outputs=(Output("cull_mask", 4, lambda s: CULL_TILE, dtype="u4"),),
                map_variants=(), enabled=lambda s: s.cull)


def main_pass(trace="trace/sphere.glsl", start: str = "start/camera.glsl", inputs=(),
              defines=lambda s, d: {}, uniforms=lambda s, info: {}, input_filter=lambda s, name: True) -> Pass:
    """The full-resolution pass: primary rays (from `start`), traced by `trace` (a file, or a
    function of the settings), then shaded; with `cull`, from the cull pass's masks."""
    trace_of = trace if callable(trace) else (lambda s: trace)
    return Pass(
        name="main", fragment="passes/main.frag", inputs=("cull_mask", *inputs),
        outputs=(Output("color", 4), Output("aux", 4), Output("counts", 4)),
        defines=lambda s, d: {"VALIDATE_START": 0, "PROJECT_HITS": s.project_hits, "PROFILE_CUT": s.profile_cut,
                              "SHADOW_COUNT": s.shadow_count,
                              **defines(s, d)},
        aliases=lambda s: {"trace/method.glsl": trace_of(s), "start/method.glsl": start},
        uniforms=lambda s, info: {**_trace_uniforms(s, trace_of(s)), **uniforms(s, info)},
        input_filter=lambda s, name: (s.cull if name == "cull_mask" else input_filter(s, name)),
        tiles=True,
    )


def _sphere() -> Method:
    return Method("sphere", (cull_pass(), main_pass()), "sphere tracing from the camera: the ground truth").check()


# ---- skipping -------------------------------------------------------------------------

def _low(s: TraceSettings) -> int:
    return s.lowres_factor


def _prepass_defines(s: TraceSettings, d: dict) -> dict:
    mode = HeadStartMode[s.head_start.upper()]
    return {"HEAD_START_MODE": int(mode), "PREPASS_SHADOW_LIGHTS": prepass_shadow_lights(s, d),
            # only the paper's mode terminates early (prepass.frag reads it under its #if)
            **({"EARLY_TERMINATION": int(s.early_termination)} if mode is HeadStartMode.PAPER else {})}


def _lowres_uniforms(s: TraceSettings, info: FrameInfo) -> dict:
    return {"uLowFactor": s.lowres_factor}


def _prepass_uniforms(s: TraceSettings, info: FrameInfo) -> dict:
    # the cone holds every full-resolution ray of the texel: its half angle reaches the
    # texel's corners (half a diagonal of f pixels), with a margin to spare
    half_diagonal = s.lowres_factor * info.pixel_size * PIXEL_HALF_DIAGONAL * CONE_MARGIN
    if HeadStartMode[s.head_start.upper()] is HeadStartMode.PAPER:
        mode = {"uEarlyEps": s.early_eps, "uEarlyEpsFootprint": s.early_eps_footprint}
    else:
        mode = {"uConeTan": half_diagonal, "uConeRadius": half_diagonal, "uConeEps": s.cone_eps}
    return {**_lowres_uniforms(s, info), "uPreMaxSteps": s.prepass_max_steps, "uHitEps": s.hit_eps, **mode}


def inflation(scene, gen, s: TraceSettings) -> dict[int, float]:
    """Per-primitive pre-pass scale: inflate by s, deflate where the camera is inside; the
    other way round for subtracted shapes (the paper's section 3.2)."""
    if s.head_start != "paper" or not s.scaling or s.scale_factor == 1.0:
        return {}
    eye = camera_frame(scene.camera)[:3, 3]
    inside = reference.primitive_values(gen.flat, eye)
    out = {}
    for fn, subtracted in _primitives_with_parity(gen.flat):
        cam_inside = inside.get(fn.index, 1.0) < 0.0
        out[fn.index] = s.scale_factor if (cam_inside == subtracted) else 1.0 / s.scale_factor
    return out


def _primitives_with_parity(flat):
    def walk(fn, subtracted):
        if fn.category == PRIMITIVE:
            yield fn, subtracted
            return
        sub = fn.spec.cuts
        for i, c in enumerate(fn.children):
            yield from walk(c, subtracted ^ (sub and i > 0))
    for r in flat.roots:
        yield from walk(r, False)


def _skipping() -> Method:
    prepass = Pass(
        name="prepass", fragment="passes/prepass.frag",
        outputs=(Output("head_start", 4, _low), Output("prepass_steps", 4, _low),
                 *(Output(f"shadow_start_{i}", 4, _low) for i in range(SHADOW_TARGETS))),
        defines=_prepass_defines, uniforms=_prepass_uniforms,
        map_variants=("map", "mapPre"), tiles=True)
    main = main_pass(trace=lambda s: TRACE_FILES[s.full_trace], start="start/headstart.glsl",
                     inputs=("head_start", *(f"shadow_start_{i}" for i in range(SHADOW_TARGETS))),
                     defines=lambda s, d: {"VALIDATE_START": int(s.validate_start),
                                           "PREPASS_SHADOW_LIGHTS": prepass_shadow_lights(s, d)},
                     uniforms=lambda s, info: {**_lowres_uniforms(s, info), "uShadowCutoff": float(s.shadow_cutoff)})
    return Method("skipping", (cull_pass(), prepass, main),
                  "low-res pre-pass head start (inflated SDFs + early termination, or a cone test), then "
                  "sphere tracing at full resolution",
                  prepare=inflation,
                  counters=(Counter("prepass_steps", 0, "primary"), Counter("prepass_steps", 1, "shadow"),
                            Counter("prepass_steps", 2, "primitives"))).check()


# ---- baselines ------------------------------------------------------------------------

def _enhanced() -> Method:
    return Method("enhanced", (cull_pass(), main_pass(trace="trace/enhanced.glsl")),
                  "Keinert et al. 2014: over-relaxation with the overlap check, screen-space error").check()


def _relaxed() -> Method:
    return Method("relaxed", (cull_pass(), main_pass(trace="trace/relaxed.glsl")),
                  "Ban and Valasek 2023: auto-relaxed steps from the slope estimate").check()


def ipr_factors(s: TraceSettings) -> list[int]:
    """The pyramid's texel sizes, coarsest first: 2^levels ... 2 (16, 8, 4, 2 for four levels)."""
    return [2 ** k for k in range(s.ipr_levels, 0, -1)]


def _ipr() -> Method:
    """Inverted pyramid rendering (Polychronakis et al. 2023): cone-marched levels, each from the
    filtered coarser one; the full pass starts from the finest. No accelerated shadows."""
    passes = []
    max_levels = 6
    for level in range(max_levels):
        def factor(s, level=level):
            fs = ipr_factors(s)
            return fs[min(level, len(fs) - 1)]

        def parent_factor(s, level=level):
            fs = ipr_factors(s)
            return fs[min(level - 1, len(fs) - 1)] if level > 0 else 1
        passes.append(Pass(
            name=f"ipr_{level}", fragment="passes/ipr_level.frag",
            inputs=((f"ipr_level_{level - 1}", "uParent"),) if level > 0 else (),
            outputs=(Output(f"ipr_level_{level}", 4, factor),),
            defines=lambda s, d, level=level: {"HAS_PARENT": int(level > 0)},
            uniforms=lambda s, info, factor=factor, parent_factor=parent_factor: {
                "uLevelFactor": factor(s), "uParentFactor": parent_factor(s), "uConeEps": s.cone_eps,
                "uPreMaxSteps": s.prepass_max_steps},
            map_variants=("map",),
            enabled=lambda s, level=level: level < s.ipr_levels))
    main = main_pass(trace="trace/sphere.glsl", start="start/ipr.glsl",
                     inputs=tuple((f"ipr_level_{lv}", "uPyramid") for lv in range(max_levels)),
                     defines=lambda s, d: {"VALIDATE_START": int(s.validate_start)},
                     uniforms=lambda s, info: {"uFinestFactor": ipr_factors(s)[-1]},
                     input_filter=lambda s, name: name == f"ipr_level_{s.ipr_levels - 1}")
    return Method("ipr", (cull_pass(), *passes, main), "inverted pyramid: cone-marched levels 1/16 .. 1/2, then full res",
                  counters=(*(Counter(f"ipr_level_{lv}", 2, "primary") for lv in range(max_levels)),
                            *(Counter(f"ipr_level_{lv}", 3, "primitives") for lv in range(max_levels)))).check()


def _oracle() -> Method:
    """Benchmark only: every ray starts just before the ground truth's hit (an external input)."""
    return Method("oracle", (cull_pass(), main_pass(start="start/oracle.glsl", inputs=("oracle_t",),
                                       defines=lambda s, d: {"VALIDATE_START": int(s.validate_start)},
                                       uniforms=lambda s, info: {"uOracleMargin": s.oracle_margin}),),
                  "rays start just before the ground-truth hit: the floor for any head start",
                  external_inputs=("oracle_t",)).check()


def _skipping_without_prepass() -> Method:
    """The ablation with the pre-pass switched off: the full pass from the camera."""
    return Method("skipping", (cull_pass(), main_pass(trace=lambda s: TRACE_FILES[s.full_trace])),
                  "skipping without its pre-pass").check()


def _skipping_for(settings: TraceSettings | None) -> Method:
    return _skipping_without_prepass() if settings is not None and not settings.prepass else _skipping()


# ---- the catalog ----------------------------------------------------------------------

class Role(enum.Enum):
    """What a method is to the project."""
    GROUND_TRUTH = "the ground truth"       # every method's error is measured against its image
    SHIPPED = "shipped"                     # the preview's default
    BASELINE = "baseline"                   # a published method, written at its best to compare with
    INSTRUMENT = "benchmark only"           # a measuring device of the benchmark: not offered to users


@dataclass(frozen=True)
class MethodEntry:
    """One tracing method, described once."""
    name: str
    label: str                         # Blender's menu
    description: str                   # the tooltip and the command line's help
    colour: str                        # the benchmark's plots
    role: Role
    # the settings only this method (or a few) reads, beyond those every method reads (the step
    # limits, thresholds, shadows, culling, layout): the Advanced panel shows these, and
    # tests/core/test_method_catalog.py checks its pass graph reads them and no other method's
    reads: tuple[str, ...]
    build: Callable[["TraceSettings | None"], Method]

    @property
    def offered(self) -> bool:
        return self.role is not Role.INSTRUMENT

    def reads_for(self, settings) -> tuple[str, ...]:
        """The settings this method reads with these values (the Advanced panel's rows): those of
        its reads that apply with them (a setting's own `applies`: the paper mode's inflation), where
        the method reads the setting that switches them (ipr reads the cone's epsilon whatever the
        head start's mode, which it does not read)."""
        described = type(settings).FIELDS

        def switched(fd):
            return fd.applies is not None and fd.applies.name in self.reads
        return tuple(n for n in self.reads if not switched(described[n]) or applies(described[n], settings))


CATALOG: tuple[MethodEntry, ...] = (
    MethodEntry("sphere", "Sphere Tracing", "plain sphere tracing (Hart 1996) from the camera: the ground truth",
                "#444444", Role.GROUND_TRUTH, (), lambda s: _sphere()),
    MethodEntry("enhanced", "Enhanced", "over-relaxed sphere tracing (Keinert et al. 2014)",
                "#1f77b4", Role.BASELINE, ("omega",), lambda s: _enhanced()),
    MethodEntry("relaxed", "Auto-Relaxed", "auto-relaxed sphere tracing (Bán and Valasek 2023)",
                "#2ca02c", Role.BASELINE, ("relax_b", "omega_max"), lambda s: _relaxed()),
    MethodEntry("ipr", "Inverted Pyramid", "inverted pyramid rendering (Polychronakis et al. 2023)",
                "#9467bd", Role.BASELINE, ("ipr_levels", "cone_eps", "prepass_max_steps", "validate_start"),
                lambda s: _ipr()),
    MethodEntry("skipping", "Skipping Spheres", "a low-resolution pre-pass gives every ray a head start (the paper); "
                "the fastest here",
                "#d62728", Role.SHIPPED,
                ("prepass", "full_trace", "relax_b", "omega_max", "lowres_factor", "head_start", "scaling",
                 "scale_factor", "early_termination", "early_eps", "early_eps_footprint", "cone_eps",
                 "validate_start", "prepass_max_steps", "shadow_prepass", "shadow_cutoff"),
                _skipping_for),
    MethodEntry("oracle", "Oracle", "rays start just before the ground-truth hit: the floor for any head start",
                "#ff7f0e", Role.INSTRUMENT, ("oracle_margin", "validate_start"), lambda s: _oracle()),
)
_ENTRIES = {e.name: e for e in CATALOG}
#: the settings some method reads and not every one (the Advanced panel's method-specific rows)
SPECIFIC = frozenset(n for e in CATALOG for n in e.reads)


def entry(name: str) -> MethodEntry:
    try:
        return _ENTRIES[name]
    except KeyError:
        raise RenderError(f"unknown method '{name}' (available: {', '.join(offered())})") from None


def offered() -> tuple[str, ...]:
    """The methods a user may choose, in the catalog's order."""
    return tuple(e.name for e in CATALOG if e.offered)


def of_role(role: Role) -> tuple[str, ...]:
    return tuple(e.name for e in CATALOG if e.role is role)


GROUND_TRUTH = of_role(Role.GROUND_TRUTH)[0]
DEFAULT = of_role(Role.SHIPPED)[0]


def get(name: str, settings: TraceSettings | None = None) -> Method:
    """The method's pass graph for these settings."""
    return entry(name).build(settings)


def available() -> list[str]:
    """Every method the renderer runs, instruments included (the benchmark's --methods)."""
    return sorted(_ENTRIES)
