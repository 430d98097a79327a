"""The paper's four scenes at full size with the ground truth: pictures, node counts, cost, checks.

Each scene is rendered through headless Blender (preset -> empties -> extraction) and
directly from the preset, and the two images must be identical. The Blender loader is
passed in, so this module never imports bpy.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from ..core import preset
from ..core.imagefile import write_png
from ..core.preset import PAPER_SCENES
from ..core.scene import Scene
from ..gpu.renderer import Renderer
from ..gpu.settings import ground_truth
from .report import markdown_table, replace_section

STEP_LIMIT_MAX_FRACTION = 0.005


def gallery(out_dir: Path, size: tuple[int, int], scenes=PAPER_SCENES,
            blender_loader: Callable[[str], Scene] | None = None, renderer: Renderer | None = None,
            progress: Callable[[str], None] = lambda s: None) -> list[dict]:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    renderer = renderer or Renderer()
    rows = []
    for name in scenes:
        progress(name)
        direct = preset.load(name)
        frame = renderer.render(direct, ground_truth(), size=size)
        same = None
        if blender_loader is not None:
            via_blender = renderer.render(blender_loader(name), ground_truth(), size=size)
            same = bool(np.array_equal(frame.rgba, via_blender.rgba) and np.array_equal(frame.depth, via_blender.depth))
        image = out_dir / f"{name}_sphere.png"
        write_png(image, frame.rgba)
        px = frame.width * frame.height
        st = frame.stats
        limited = float(np.count_nonzero(frame.step_limit)) / px
        nonfinite = int(np.count_nonzero(~np.isfinite(frame.rgba).all(axis=-1)))
        rows.append({
            "scene": name, "title": direct.name, "image": image.name, "nodes": direct.node_count,
            "lights": len(direct.lights), "primary_per_px": st.steps.primary / px,
            "shadow_per_px": st.steps.shadow / px, "total_per_px": st.steps_per_pixel,
            "step_limit_fraction": limited, "nonfinite_pixels": nonfinite, "frame_ms": st.frame_ms,
            "same_through_blender": same, "device": st.device,
            "passed": nonfinite == 0 and limited < STEP_LIMIT_MAX_FRACTION and same is not False,
        })
    return rows


def table(rows: list[dict], size: tuple[int, int], image_prefix: str = "") -> str:
    header = ["scene", "nodes", "lights", "evaluations / px (primary + shadow)", "rays at step limit",
              "NaN/Inf px", "same through Blender"]
    body = [[r["title"], r["nodes"], r["lights"],
             f"{r['total_per_px']:.1f} ({r['primary_per_px']:.1f} + {r['shadow_per_px']:.1f})",
             f"{100 * r['step_limit_fraction']:.3f} %", r["nonfinite_pixels"],
             {True: "yes, bit for bit", False: "NO", None: "not checked"}[r["same_through_blender"]]]
            for r in rows]
    pics = " ".join(f"![{r['title']}]({image_prefix}{r['image']})" for r in rows)
    w, h = size
    return (f"Ground truth (`sphere`) at {w}x{h}, 1 sample per pixel, shadows as each preset sets them:\n\n"
            f"{markdown_table(header, body)}\n\n{pics}\n")


def update_readme(readme: Path, rows: list[dict], size, image_prefix: str, command: str) -> None:
    text = table(rows, size, image_prefix) + f"\nMade by `{command}`.\n"
    replace_section(readme, "gallery", text)
