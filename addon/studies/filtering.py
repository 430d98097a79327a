"""What the checker's footprint filter does to the error against the converged image.

Plain sphere tracing of the four paper scenes (shadows off, so only the patterns differ) at 1 and 4
samples per pixel, each with the checker box-filtered over its sample's footprint, as shipped, and
point-sampled (a filter width of almost nothing), both against the scene's converged image:

    python -m addon filtering --size 480x270 --out docs/filtering.md
"""
from __future__ import annotations

from pathlib import Path

from ..core.preset import PAPER_SCENES as SCENES


def measure(size=(480, 270), cache: Path | None = None, scenes=SCENES) -> list[dict]:
    from ..core import preset
    from ..gpu.renderer import Renderer
    from ..gpu.settings import ground_truth
    from ..eval.converged import ConvergedCache, against
    r = Renderer()
    conv_cache = ConvergedCache(cache)
    rows = []
    try:
        for name in scenes:
            base = preset.load(name).with_render(shadows=False)
            conv = conv_cache.rgba(r, base, size, name)
            for spp in (1, 4):
                scene = base.with_render(spp=spp)
                filtered = against(conv, r.render(scene, ground_truth(), size=size).rgba)
                point = against(conv, r.render(scene, ground_truth(), size=size, filter_side=1e6).rgba)
                rows.append({"scene": name, "spp": spp, "filtered": filtered, "point": point})
    finally:
        r.release()
    return rows


def table(rows: list[dict]) -> str:
    lines = ["| scene | spp | filtered: PSNR / FLIP | point-sampled: PSNR / FLIP | the filter gains |",
             "|---|---|---|---|---|"]
    for x in rows:
        f, p = x["filtered"], x["point"]
        lines.append(f"| {x['scene']} | {x['spp']} | {f['psnr']:.2f} dB / {f['flip']:.4f} | "
                     f"{p['psnr']:.2f} dB / {p['flip']:.4f} | {f['psnr'] - p['psnr']:+.2f} dB |")
    return "\n".join(lines)


def page_body(args, size) -> str:
    """The page's text: the measurement and its table (studies/commands/common.py's page_command does
    the rest)."""
    return (f"plain sphere tracing, shadows off, against the converged image of each frame\n\n"
            f"{table(measure(size, Path(args.cache) if args.cache else None))}\n")
