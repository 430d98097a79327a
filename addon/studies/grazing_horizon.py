"""Grazing horizon (issue 24, item 7): the stress case sunk_spheres (300 pebbles half sunk in a plane,
seen level from 25 cm above it), measured as the issue measured it, with an instanced program's
primary rays on their tile's lists alone (as before) and leaving them for the cells' lists after
RAY_CELLS_AFTER iterations (as now).

    python -m addon grazing-horizon [--size 480x270] [--out docs/grazing_horizon.md]

What failed was not the head start: just below the horizon a ray creeps towards the plane in
thousands of steps, and with the tile's lists every step walks every pebble whose bound meets the
tile's frustum (about 160), so the invocation reaches llvmpipe's loop cap (the ITER guard stops it
at ITER_BUDGET and flags the pixel) after a few hundred steps: `sphere` stops short of the plane
there, the converged image cannot be made, and `skipping`, whose head start saves it most of
those steps, lands where `sphere` does not. The cells' lists hold the few pebbles near a point,
sorted so that the walk stops at the first that cannot be nearer.

Per row: capped pixels (a loop stopped at the iteration budget), the surface pixels `skipping`
misses that `sphere` hits, PSNR of both against the converged image and what skipping adds over
sphere at the same sample count, and a warm frame's CPU time (llvmpipe) of each. `cost_elsewhere`
checks that scenes whose rays never reach RAY_CELLS_AFTER render the same image at the same cost."""
from __future__ import annotations

import time

import numpy as np

TILES_ONLY = 1 << 30
NOTE = ("With the tile's lists alone the rays below the horizon reach the iteration budget: sphere "
        "stops short of the plane there, the converged image cannot be made with them (it is made "
        "with the cells' lists), and a frame costs what the tile holds at every step.")          # RAY_CELLS_AFTER out of reach: the tile's lists alone


def _warm(renderer, scene, settings, size):
    renderer.render(scene, settings, size=size)
    t0 = time.perf_counter()
    f = renderer.render(scene, settings, size=size)
    return f, (time.perf_counter() - t0) * 1e3


def measure(size=(480, 270), spps=(1, 4), shadows=(False, True)) -> list[dict]:
    from ..gpu.renderer import Renderer
    from ..gpu.settings import TraceSettings
    from . import stress
    from ..eval.converged import against, render_converged
    from ..eval.metrics import missed_surface
    rows = []
    r = Renderer()
    try:
        for sh in shadows:
            base = stress.sunk_spheres().with_render(shadows=sh)
            conv, _ = render_converged(r, base, size)          # with the cells' lists: no pixel capped
            for spp in spps:
                scene = base.with_render(spp=spp)
                for label, after in (("tile lists only", TILES_ONLY), ("cells after the budget", None)):
                    r.ray_cells_after = after if after is not None else _default_after()
                    ref, ref_ms = _warm(r, scene, TraceSettings(method="sphere"), size)
                    f, ms = _warm(r, scene, stress.method_settings("skipping"), size)
                    missed = missed_surface(ref.depth, f.depth, ref_limited=ref.step_limit)
                    a, b = against(conv, ref.rgba), against(conv, f.rgba)
                    rows.append({"shadows": sh, "spp": spp, "lists": label,
                                 "sphere_capped": ref.stats.capped_pixels,
                                 "skipping_capped": f.stats.capped_pixels + f.stats.capped_texels,
                                 "missed_fraction": float(missed.mean()),
                                 "sphere_psnr": a["psnr"], "skipping_psnr": b["psnr"],
                                 "added_db": a["psnr"] - b["psnr"], "sphere_ms": ref_ms, "skipping_ms": ms,
                                 "sphere_steps": ref.stats.steps_per_pixel, "skipping_steps": f.stats.steps_per_pixel})
        r.ray_cells_after = _default_after()
    finally:
        r.release()
    return rows


def _default_after() -> int:
    from ..core.constants import RAY_CELLS_AFTER
    return RAY_CELLS_AFTER


def cost_elsewhere(size=(240, 135), cases=(("grid", 400), ("random", 400))) -> list[dict]:
    """Scenes of the scaling benchmark, whose rays stay under RAY_CELLS_AFTER: the same image (the
    largest channel difference) and a warm frame's time with the tile's lists alone and with the switch."""
    from ..gpu.renderer import Renderer
    from . import scaling, scaling_scenes
    rows = []
    r = Renderer()
    try:
        for layout, n in cases:
            scene = scaling_scenes.scene(layout, n)
            s = scaling.settings_for("lists", "skipping")
            r.ray_cells_after = TILES_ONLY
            a, a_ms = _warm(r, scene, s, size)
            r.ray_cells_after = _default_after()
            b, b_ms = _warm(r, scene, s, size)
            rows.append({"scene": f"{layout} {n}", "tiles_ms": a_ms, "switch_ms": b_ms,
                         "max_difference": float(np.abs(a.rgba - b.rgba).max())})
    finally:
        r.release()
    return rows


def report(rows, elsewhere=()) -> str:
    lines = ["| shadows | spp | primary rays' lists | capped pixels: sphere / skipping | surface skipping misses "
             "| PSNR vs converged: sphere / skipping | skipping adds | steps per pixel: sphere / skipping "
             "| warm frame, llvmpipe: sphere / skipping |", "|---|---|---|---|---|---|---|---|---|"]
    for x in rows:
        lines.append(f"| {'on' if x['shadows'] else 'off'} | {x['spp']} | {x['lists']} | {x['sphere_capped']} / "
                     f"{x['skipping_capped']} | {100 * x['missed_fraction']:.2f} % | {x['sphere_psnr']:.2f} / "
                     f"{x['skipping_psnr']:.2f} dB | {x['added_db']:+.2f} dB | {x['sphere_steps']:.1f} / "
                     f"{x['skipping_steps']:.1f} | {x['sphere_ms']:.0f} / {x['skipping_ms']:.0f} ms |")
    if elsewhere:
        lines += ["", "| scene (skipping, instanced) | warm frame: tile lists only / with the switch | "
                  "largest difference |", "|---|---|---|"]
        for x in elsewhere:
            lines.append(f"| {x['scene']} | {x['tiles_ms']:.0f} / {x['switch_ms']:.0f} ms | {x['max_difference']:.2g} |")
    return "\n".join(lines)


def page_body(args, size) -> str:
    """The page's text: the measurement and its table (each study's page is alike in shape on purpose:
    studies/commands/common.py's page_command does the rest)."""
    return (f"llvmpipe (CPU times). The stress case sunk_spheres; *skipping adds* is sphere's PSNR against "
            f"the converged image minus skipping's (negative: skipping is the nearer). {NOTE}\n\n"
            f"{report(measure(size), cost_elsewhere())}\n")
