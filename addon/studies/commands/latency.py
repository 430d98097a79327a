"""python -m addon latency: the live preview's edit latency (headless Blender)."""
from __future__ import annotations

import shlex

from ...commands.common import UsageError, check_pages, frame_size, out_folder, require_bpy
from ...core.preset import PAPER_SCENES
from ...core.scene import SPP_CHOICES


def add_parser(sub):
    la = sub.add_parser("latency", help="the live preview's edit latency and CPU time per edit (headless Blender)")
    la.add_argument("--scenes", nargs="+", default=[*PAPER_SCENES, "grid1200"],
                    help="presets, and grid1200 (1,200 primitives)")
    la.add_argument("--size", type=frame_size, default=(960, 540))
    la.add_argument("--grid-size", type=frame_size, default=(240, 135),
                    help="frame size of grid1200 (its CPU time per edit does not depend on it)")
    la.add_argument("--spp", type=int, choices=SPP_CHOICES, default=4, help="the panel's samples (full quality)")
    la.add_argument("--edits", type=int, default=10, help="edits per scene (the median is reported)")
    la.add_argument("--out", default="docs/latency")
    la.add_argument("--readme", nargs="+", metavar="PAGE",
                    help="rewrite the latency sections these Markdown files hold (the README's summary line, "
                         "the table in docs/benchmark.md)")
    return la


def run(args) -> int:
    """Edit latency of the live preview (needs bpy: the interface's own code, headless)."""
    import json as _json

    from ...core.fileio import atomic_write_text
    from .. import latency
    from ..report import replace_sections
    if args.edits < 1:
        raise UsageError(f"--edits {args.edits}: give 1 or more")
    check_pages(args.readme, "latency sections")
    out = out_folder(args.out)
    scenes = latency.scenes(args.scenes, args.size, args.grid_size)      # a bad name is one line, before bpy
    require_bpy()
    from ...blender.studies.latency import measure
    rows = measure(scenes, args.spp, args.edits)
    out.mkdir(parents=True, exist_ok=True)
    command = f"python -m addon {shlex.join(args.argv)}"
    atomic_write_text(out / "results.json", _json.dumps({"command": command, "rows": rows}, indent=1) + "\n")
    text = (f"`{command}` [{rows[0]['device'] if rows else ''}]: the median of {args.edits} edits each moving one "
            f"empty; CPU times are the threads' own (time.thread_time), the rest wall-clock:\n\n"
            f"{latency.table(rows)}\n")
    atomic_write_text(out / "results.md", "# Edit latency of the live preview\n\n" + text)
    print(text, end="")
    if args.readme:
        replace_sections(args.readme, {"latency": text,
                                       "latency-summary": lambda page: latency.summary(rows, out / "results.md", page,
                                                                                       command)})
    return 0
