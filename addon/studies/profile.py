"""Where a frame's time goes: the full pass with parts of it left out, timed side by side.

Each row is the same frame with more of the full pass cut (PROFILE_CUT in shaders/passes/
main.frag): the trace cut to one evaluation (every ray starts at the ground truth's hit, as
the oracle does with no margin), then shading, normals and materials left out, then the pass
writing constants (the pipeline's own cost). The differences between rows are what each part
costs; (frame - fixed) / (evaluations - fixed evaluations) is the cost of one more step. Rows
are timed in interleaved rounds in one process and the fastest run of each is kept (on a
shared CPU the fastest is the one least disturbed).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..gpu.renderer import Renderer
from ..gpu.settings import TraceSettings, ground_truth, method_defaults

CUT_SHADING, CUT_NORMALS, CUT_MATERIALS, CUT_ALL = 1, 2, 4, 8


@dataclass
class ProfileRow:
    label: str
    frame_ms: float
    evaluations_per_pixel: float
    pass_ms: dict
    device: str = ""


def _rows(settings: TraceSettings) -> list[tuple[str, TraceSettings, bool]]:
    fixed = method_defaults("oracle").with_(oracle_margin=0.0, max_steps=1, cull=settings.cull)
    return [
        (f"frame ({settings.method})", settings, False),
        ("trace cut to one step (the fixed cost)", fixed, True),
        ("  and no shading", fixed.with_(profile_cut=CUT_SHADING), True),
        ("  and no normals", fixed.with_(profile_cut=CUT_SHADING | CUT_NORMALS), True),
        ("  and no materials", fixed.with_(profile_cut=CUT_SHADING | CUT_NORMALS | CUT_MATERIALS), True),
        ("pipeline only (constants written)", fixed.with_(profile_cut=CUT_ALL), True),
    ]


def profile(scene, settings: TraceSettings, size, rounds: int = 5, renderer: Renderer | None = None) -> list[ProfileRow]:
    from .bench import oracle_inputs
    renderer = renderer or Renderer()
    ref = renderer.render(scene, ground_truth(), size=size)
    oracle = oracle_inputs(scene, ref)
    rows = _rows(settings)
    best: list[float] = [float("inf")] * len(rows)
    frames: list = [None] * len(rows)
    for _, s, needs in rows:                        # compile, and build llvmpipe's variants, untimed
        renderer.render(scene, s, size=size, inputs=oracle if needs else None)
    for _ in range(rounds):
        for i, (_, s, needs) in enumerate(rows):
            f = renderer.render(scene, s, size=size, inputs=oracle if needs else None)
            if f.stats.frame_ms < best[i]:
                best[i], frames[i] = f.stats.frame_ms, f
    out = []
    for (label, _, _), ms, f in zip(rows, best, frames):
        px = f.width * f.height
        out.append(ProfileRow(label, ms, f.stats.steps.total / px, f.stats.pass_ms, f.stats.device))
    return out


def table(rows: list[ProfileRow]) -> str:
    frame, fixed = rows[0], rows[1]
    lines = ["| part of the frame | ms | share of the frame | evaluations / px |", "|---|---|---|---|"]
    lines.append(f"| {frame.label} | {frame.frame_ms:.1f} | 100 % | {frame.evaluations_per_pixel:.2f} |")
    pre = sum(ms for name, ms in frame.pass_ms.items() if name != "main")
    parts = [("passes before the full one (pre-pass, pyramid, culling)", pre),
             ("the trace beyond its first step", frame.frame_ms - fixed.frame_ms - pre)]
    names = ["shading (lights, shadows, sky, fog)", "normals (four evaluations)", "materials (mapMat)",
             "node data reads, the first evaluation, ray set-up"]
    for name, a, b in zip(names, rows[1:5], rows[2:6]):
        parts.append((name, a.frame_ms - b.frame_ms))
    parts.append(("the pass itself (targets, rasterisation)", rows[5].frame_ms))
    for name, ms in parts:
        lines.append(f"| {name} | {ms:.1f} | {100 * ms / frame.frame_ms:.0f} % | |")
    steps = frame.evaluations_per_pixel - fixed.evaluations_per_pixel
    if steps > 0:
        lines.append(f"| one more step (per evaluation / px) | {(frame.frame_ms - fixed.frame_ms) / steps:.2f} | | |")
    return "\n".join(lines)
