"""Where steep twists and bends stop rendering alike (issue 24, item 8): a 0.6 x 0.6 x 1.6 m box
under a twist or a bend, 128x72, the share of `sphere`'s surface pixels each method misses (pixels
where `sphere` stopped at its step limit left out), rendered past the limit the kinds set.

    python -m addon warp-rates [--out docs/warp_rates.md]

A warp's slope over its operands grows with its rate times their distance from its axis: the
measure is the same for a box half the size at twice the rate (checked: 0.5 and 2 times the box
at 2 and 0.5 times the rate miss the same pixels within 0.1 %). Every method agrees with `sphere`
up to a twist's slope of about 7 and a bend's of about 15 (rate 15 on this box); beyond, the
cone-based and over-relaxed methods miss 0.1 to 1.3 % at rate 20 to 30 and up to 65 % from 100,
while `relaxed`, which steps back when it overshoots, stays within 1.2 %. The catalog's
`max_slope` (twist 7.5, bend 15.5) refuses a steeper warp by name, with the largest rate its
operands allow."""
from __future__ import annotations

import numpy as np

RATES = (6, 10, 15, 20, 30, 100, 300, 1000)
METHODS = ("enhanced", "relaxed", "ipr", "skipping")


def measure(size=(128, 72), rates=RATES, kinds=("twist", "bend"), scale: float = 1.0) -> list[dict]:
    from ..core import catalog, flatten
    from ..core.scene import Camera, make_node
    from ..gpu.renderer import Renderer
    from ..gpu.settings import TraceSettings
    from . import stress
    from ..eval.metrics import missed_surface
    r = Renderer()
    rows = []
    flatten.WARP_SLOPE_CHECK = False               # render past the limit, to show what it guards
    try:
        for kind in kinds:
            for rate in rates:
                box = make_node("b", "box", {"size": (0.6 * scale, 0.6 * scale, 1.6 * scale)})
                warp = make_node("w", kind, {"rate": float(rate) / scale}, children=[box])
                scene = stress.case_scene([warp], Camera(location=(0, -4 * scale, 0.5 * scale), rotation_euler=(1.45, 0, 0)))
                fn = flatten.flatten(scene).roots[0]
                spec = catalog.get(kind)
                slope = float(spec.lipschitz(fn.param_values, fn.children[0].bound))
                ref = r.render(scene, TraceSettings(method="sphere"), size=size)
                hit = max(1, int((ref.depth < 1e9).sum()))
                row = {"kind": kind, "rate": float(rate) / scale, "slope": slope, "refused": slope > spec.max_slope,
                       "sphere_step_limit": float(np.count_nonzero(ref.step_limit)) / ref.step_limit.size}
                for m in METHODS:
                    f = r.render(scene, TraceSettings(method=m), size=size)
                    row[m] = float(missed_surface(ref.depth, f.depth, ref_limited=ref.step_limit).sum()) / hit
                rows.append(row)
    finally:
        flatten.WARP_SLOPE_CHECK = True
        r.release()
    return rows


def table(rows) -> str:
    head = "| warp | rate (rad/m) | slope | refused | " + " | ".join(f"{m} misses" for m in METHODS) + " |"
    lines = [head, "|" + "---|" * (4 + len(METHODS))]
    for row in rows:
        lines.append(f"| {row['kind']} | {row['rate']:g} | {row['slope']:.3g} | {'yes' if row['refused'] else 'no'} | "
                     + " | ".join(f"{100 * row[m]:.1f} %" for m in METHODS) + " |")
    return "\n".join(lines)


def page_body(args, size) -> str:
    """The page's text: the measurement and its table (each study's page is alike in shape on purpose:
    studies/commands/common.py's page_command does the rest)."""
    return (f"llvmpipe, {size[0]}x{size[1]}: a 0.6 x 0.6 x 1.6 m box under the warp; the share of sphere "
            f"tracing's surface pixels each method misses, rendered past the limit (the rows marked refused "
            f"are what the catalog's max_slope now refuses).\n\n{table(measure(size))}\n")
