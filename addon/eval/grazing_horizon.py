"""Grazing horizon (issue 24, item 7): the stress case sunk_spheres (300 pebbles half sunk in a plane,
seen level from 25 cm above it) against the plane's analytic depth.

    python -m addon.eval.grazing_horizon [--size 480x270]

For every pixel where `sphere` and a method disagree by more than 1 % in depth (the missed-surface
measure without its step-limit exclusion), the analytic depth of the plane z = 0 along the pixel's
ray says who is right, and the frames' step-limit and iteration-budget flags say why. Measured on
llvmpipe (2026-12-24, 480x270): 2,552 such pixels, all in the rows just below the horizon; there
`skipping` is within 1.2 % of the plane on median and beyond it on none, while `sphere` stops
9 % short on median: the rays loop over their tile's list at every step and reach llvmpipe's
65,535-iteration budget (the ITER guard) after a few hundred steps."""
from __future__ import annotations

import argparse

import numpy as np


def measure(size=(480, 270), methods=("skipping",)) -> list[dict]:
    from ..core.camera import pixel_rays
    from ..gpu.renderer import Renderer
    from ..gpu.settings import TraceSettings
    from . import stress
    from .metrics import missed_surface
    scene = stress.sunk_spheres()
    r = Renderer()
    rows = []
    try:
        ref = r.render(scene, TraceSettings(method="sphere"), size=size)
        for m in methods:
            f = r.render(scene, stress._method_settings(m), size=size)
            off = missed_surface(ref.depth, f.depth)
            ys, xs = np.nonzero(off)
            px = np.stack([xs + 0.5, ys + 0.5], axis=1).astype(np.float64)
            ro, rd, _tmin, zscale = pixel_rays(scene.camera, size[0], size[1], px)
            with np.errstate(divide="ignore", invalid="ignore"):
                plane = np.where(rd[:, 2] < 0, -ro[:, 2] / rd[:, 2] * zscale, np.inf)
            ok = np.isfinite(plane) & (plane <= scene.camera.clip_end)   # beyond the far clip: no hit is right
            rel = lambda d: (d[ys, xs][ok] - plane[ok]) / plane[ok]
            rows.append({"method": m, "disagreeing_pixels": int(off.sum()), "rows": sorted(set(ys.tolist())),
                         "sphere_median_short": float(-np.median(rel(ref.depth))) if ok.any() else 0.0,
                         "method_median_off": float(np.median(np.abs(rel(f.depth)))) if ok.any() else 0.0,
                         "method_beyond_plane": int((rel(f.depth) > 0.01).sum()),
                         "sphere_capped_pixels": ref.stats.capped_pixels,
                         "method_capped_pixels": f.stats.capped_pixels})
    finally:
        r.release()
    return rows


def report(rows) -> str:
    lines = ["| method | pixels disagreeing with sphere | sphere short of the plane (median) | method off the plane "
             "(median) | method beyond the plane | capped pixels: sphere / method |", "|---|---|---|---|---|---|"]
    for x in rows:
        lines.append(f"| {x['method']} | {x['disagreeing_pixels']} | {100 * x['sphere_median_short']:.1f} % | "
                     f"{100 * x['method_median_off']:.1f} % | {x['method_beyond_plane']} | "
                     f"{x['sphere_capped_pixels']} / {x['method_capped_pixels']} |")
    return "\n".join(lines)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="480x270")
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.split("x"))
    print(report(measure((w, h))))
