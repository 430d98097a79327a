"""The tracing methods as graphs of passes: a method differs in its passes, not in a copy of the renderer.

- sphere: sphere tracing from the camera, the ground truth.
- skipping: the paper's method. A low-resolution pre-pass gives every full-resolution ray
  (and shadow ray) a head start, through inflated SDFs with early termination (mode
  "paper") or a cone test that never passes a surface (mode "conservative").
"""
from __future__ import annotations

from ..core import reference
from ..core.camera import camera_frame
from ..core.catalog import PRIMITIVE
from ..core.constants import CONE_MARGIN, MAX_PREPASS_SHADOW_LIGHTS, PIXEL_HALF_DIAGONAL, HeadStartMode
from ..core.errors import RenderError
from .passes import Counter, FrameInfo, Method, Output, Pass
from .settings import TraceSettings

SHADOW_TARGETS = MAX_PREPASS_SHADOW_LIGHTS     # the pre-pass's shadow outputs: one per light it traces


def _trace_uniforms(s: TraceSettings) -> dict:
    return {"uHitEps": s.hit_eps, "uMaxSteps": s.max_steps, "uHitEpsShade": max(s.hit_eps, 0.05),
            "uRelaxB": s.relax_b, "uOmegaMax": s.omega_max,
            "uOmega": s.omega}


TRACE_FILES = {"sphere": "trace/sphere.glsl", "relaxed": "trace/relaxed.glsl", "enhanced": "trace/enhanced.glsl"}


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
        uniforms=lambda s, info: {**_trace_uniforms(s), **uniforms(s, info)},
        input_filter=lambda s, name: (s.cull if name == "cull_mask" else input_filter(s, name)),
        tiles=True,
    )


def _sphere() -> Method:
    return Method("sphere", (cull_pass(), main_pass()), "sphere tracing from the camera: the ground truth").check()


# ---- skipping -------------------------------------------------------------------------

def _low(s: TraceSettings) -> int:
    return s.lowres_factor


def _prepass_defines(s: TraceSettings, d: dict) -> dict:
    return {"HEAD_START_MODE": int(HeadStartMode[s.head_start.upper()]),
            "EARLY_TERMINATION": int(s.early_termination),
            "PREPASS_SHADOW_LIGHTS": prepass_shadow_lights(s, d)}


def _lowres_uniforms(s: TraceSettings, info: FrameInfo) -> dict:
    return {"uLowFactor": s.lowres_factor}


def _prepass_uniforms(s: TraceSettings, info: FrameInfo) -> dict:
    # the cone holds every full-resolution ray of the texel: its half angle reaches the
    # texel's corners (half a diagonal of f pixels), with a margin to spare
    half_diagonal = s.lowres_factor * info.pixel_size * PIXEL_HALF_DIAGONAL * CONE_MARGIN
    return {**_lowres_uniforms(s, info), "uPreMaxSteps": s.prepass_max_steps, "uEarlyEps": s.early_eps,
            "uEarlyEpsFootprint": s.early_eps_footprint, "uConeTan": half_diagonal, "uConeRadius": half_diagonal,
            "uConeEps": s.cone_eps, "uHitEps": s.hit_eps}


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
                     uniforms=_lowres_uniforms)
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


_BUILDERS = {"sphere": _sphere, "skipping": _skipping, "enhanced": _enhanced, "relaxed": _relaxed,
             "ipr": _ipr, "oracle": _oracle}


def get(name: str, settings: TraceSettings | None = None) -> Method:
    if name == "skipping" and settings is not None and not settings.prepass:
        return _skipping_without_prepass()
    try:
        return _BUILDERS[name]()
    except KeyError:
        raise RenderError(f"unknown method '{name}' (available: {', '.join(sorted(_BUILDERS))})") from None


def available() -> list[str]:
    return sorted(_BUILDERS)
