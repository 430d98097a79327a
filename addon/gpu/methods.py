"""The tracing methods as graphs of passes: a method differs in its passes, not in a copy of the renderer.

- sphere: sphere tracing from the camera, the ground truth.
- skipping: the paper's method. A low-resolution pre-pass gives every full-resolution ray
  (and shadow ray) a head start, through inflated SDFs with early termination (mode
  "paper") or a cone test that never passes a surface (mode "conservative").
"""
from __future__ import annotations

import math

from ..core import reference
from ..core.camera import camera_frame
from ..core.catalog import PRIMITIVE
from ..core.errors import RenderError
from .passes import FrameInfo, Method, Output, Pass
from .settings import TraceSettings

MAX_PREPASS_SHADOW_LIGHTS = 8        # four RGBA targets of two lights each; later lights trace in full
SHADOW_TARGETS = 4


def _trace_uniforms(s: TraceSettings) -> dict:
    return {"uHitEps": s.hit_eps, "uMaxSteps": s.max_steps, "uHitEpsShade": max(s.hit_eps, 0.05),
            "uProjectHits": s.project_hits, "uRelaxB": s.relax_b, "uOmegaMax": s.omega_max}


TRACE_FILES = {"sphere": "trace/sphere.glsl", "relaxed": "trace/relaxed.glsl"}


def prepass_shadow_lights(s: TraceSettings, scene_defines: dict) -> int:
    if not (s.shadow_prepass and scene_defines.get("SHADOWS")):
        return 0
    return min(int(scene_defines.get("NUM_LIGHTS", 0)), MAX_PREPASS_SHADOW_LIGHTS)


def main_pass(trace="trace/sphere.glsl", start: str = "start/camera.glsl", inputs=(),
              defines=lambda s, d: {}, uniforms=lambda s, info: {}) -> Pass:
    """The full-resolution pass: primary rays (from `start`), traced by `trace` (a file, or a
    function of the settings), then shaded."""
    trace_of = trace if callable(trace) else (lambda s: trace)
    return Pass(
        name="main", fragment="passes/main.frag", inputs=tuple(inputs),
        outputs=(Output("color", 4), Output("aux", 4)),
        defines=lambda s, d: {"VALIDATE_START": 0, **defines(s, d)},
        aliases=lambda s: {"trace/method.glsl": trace_of(s), "start/method.glsl": start},
        uniforms=lambda s, info: {**_trace_uniforms(s), **uniforms(s, info)},
    )


def _sphere() -> Method:
    return Method("sphere", (main_pass(),), "sphere tracing from the camera: the ground truth").check()


# ---- skipping -------------------------------------------------------------------------

def _low(s: TraceSettings) -> int:
    return s.lowres_factor


def _prepass_defines(s: TraceSettings, d: dict) -> dict:
    return {"HEAD_START_MODE": 0 if s.head_start == "paper" else 1,
            "EARLY_TERMINATION": int(s.early_termination),
            "PREPASS_SHADOW_LIGHTS": prepass_shadow_lights(s, d)}


def _lowres_uniforms(s: TraceSettings, info: FrameInfo) -> dict:
    return {"uLowFactor": s.lowres_factor, "uShadowEarlyEps": s.early_eps}


def _prepass_uniforms(s: TraceSettings, info: FrameInfo) -> dict:
    # the cone holds every full-resolution ray of the texel: its half angle reaches the
    # texel's corners (half a diagonal of f pixels), with 1 % to spare
    half_diagonal = s.lowres_factor * info.pixel_size * math.sqrt(0.5) * 1.01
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
        sub = fn.spec.name in ("subtraction", "smooth_subtraction")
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
        map_variants=("map", "mapPre"))
    main = main_pass(trace=lambda s: TRACE_FILES[s.full_trace], start="start/headstart.glsl",
                     inputs=("head_start", *(f"shadow_start_{i}" for i in range(SHADOW_TARGETS))),
                     defines=lambda s, d: {"VALIDATE_START": int(s.validate_start),
                                           "PREPASS_SHADOW_LIGHTS": prepass_shadow_lights(s, d)},
                     uniforms=_lowres_uniforms)
    return Method("skipping", (prepass, main),
                  "low-res pre-pass head start (inflated SDFs + early termination, or a cone test), then "
                  "sphere tracing at full resolution",
                  extras={"prepare": inflation,
                          "prepass_step_outputs": (("prepass_steps", 0), ("prepass_steps", 1))}).check()


_BUILDERS = {"sphere": _sphere, "skipping": _skipping}


def register(name: str, builder) -> None:
    _BUILDERS[name] = builder


def get(name: str) -> Method:
    try:
        return _BUILDERS[name]()
    except KeyError:
        raise RenderError(f"unknown method '{name}' (available: {', '.join(sorted(_BUILDERS))})") from None


def available() -> list[str]:
    return sorted(_BUILDERS)
