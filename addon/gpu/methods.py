"""The tracing methods as graphs of passes: a method differs in its passes, not in a copy of the renderer."""
from __future__ import annotations

from ..core.errors import RenderError
from .passes import Method, Output, Pass
from .settings import TraceSettings


def _trace_uniforms(s: TraceSettings) -> dict:
    return {"uHitEps": s.hit_eps, "uMaxSteps": s.max_steps, "uHitEpsShade": max(s.hit_eps, 0.05)}


def main_pass(trace: str = "trace/sphere.glsl", start: str = "start/camera.glsl", inputs=(),
              defines=lambda s: {}, uniforms=lambda s: {}) -> Pass:
    """The full-resolution pass: primary rays (from `start`), traced by `trace`, then shaded."""
    return Pass(
        name="main", fragment="passes/main.frag", inputs=tuple(inputs),
        outputs=(Output("color", 4), Output("aux", 4)),
        defines=defines,
        aliases=lambda s: {"trace/method.glsl": trace, "start/method.glsl": start},
        uniforms=lambda s: {**_trace_uniforms(s), **uniforms(s)},
    )


def _sphere() -> Method:
    return Method("sphere", (main_pass(),), "sphere tracing from the camera: the ground truth").check()


_BUILDERS = {"sphere": _sphere}


def register(name: str, builder) -> None:
    _BUILDERS[name] = builder


def get(name: str) -> Method:
    try:
        return _BUILDERS[name]()
    except KeyError:
        raise RenderError(f"unknown method '{name}' (available: {', '.join(sorted(_BUILDERS))})") from None


def available() -> list[str]:
    return sorted(_BUILDERS)
