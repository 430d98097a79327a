"""Where steep twists and bends stop rendering alike (issue 24, item 8): a 0.6 x 0.6 x 1.6 m box
under a twist or a bend of rate 6 to 1000 rad/m, 128x72, the share of `sphere`'s surface pixels
each method misses (pixels where `sphere` stopped at its step limit left out).

    python -m addon.eval.warp_rates

Measured on llvmpipe (2026-12-24): every method agrees with `sphere` at rate 6; at 30 the
cone-based and over-relaxed methods miss 0.3 to 1.3 %; at 100 and above 2 to 65 % (bend worst),
while `relaxed`, which steps back when it overshoots, stays within 1.2 %. The warp's distance
factor (1 / its Lipschitz bound around the operand) is the suspect: it holds for points near
the operand, but a ray's points far from the warp's axis see a steeper field."""
from __future__ import annotations

import numpy as np

RATES = (6, 30, 100, 300, 1000)
METHODS = ("enhanced", "relaxed", "ipr", "skipping")


def measure(size=(128, 72), rates=RATES, kinds=("twist", "bend")) -> list[dict]:
    from ..core.scene import Camera, make_node
    from ..gpu.renderer import Renderer
    from ..gpu.settings import TraceSettings
    from . import stress
    from .metrics import missed_surface
    r = Renderer()
    rows = []
    try:
        for kind in kinds:
            for rate in rates:
                box = make_node("b", "box", {"size": (0.6, 0.6, 1.6)})
                scene = stress._scene([make_node("w", kind, {"rate": float(rate)}, children=[box])],
                                      Camera(location=(0, -4, 0.5), rotation_euler=(1.45, 0, 0)))
                ref = r.render(scene, TraceSettings(method="sphere"), size=size)
                hit = max(1, int((ref.depth < 1e9).sum()))
                row = {"kind": kind, "rate": rate,
                       "sphere_step_limit": float(np.count_nonzero(ref.step_limit)) / ref.step_limit.size}
                for m in METHODS:
                    f = r.render(scene, TraceSettings(method=m), size=size)
                    row[m] = float(missed_surface(ref.depth, f.depth, ref_limited=ref.step_limit).sum()) / hit
                rows.append(row)
    finally:
        r.release()
    return rows


def table(rows) -> str:
    head = "| warp | rate (rad/m) | " + " | ".join(f"{m} misses" for m in METHODS) + " |"
    lines = [head, "|" + "---|" * (2 + len(METHODS))]
    for row in rows:
        lines.append(f"| {row['kind']} | {row['rate']} | " + " | ".join(f"{100 * row[m]:.1f} %" for m in METHODS) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(table(measure()))
