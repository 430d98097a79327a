"""python -m addon bake-bench: the paper scenes' bakes, each in its own process: time, peak memory and
the share spent evaluating the field (studies/bake_bench.py, docs/bake.md, the README's bake section)."""
from __future__ import annotations

import shlex

from ...commands.common import UsageError, check_output, check_pages
from ...core.preset import PAPER_SCENES


def add_parser(sub):
    b = sub.add_parser("bake-bench", help="bake the paper scenes, each in its own process: time, peak memory and "
                                          "the field's share")
    b.add_argument("--scenes", nargs="+", default=list(PAPER_SCENES))
    b.add_argument("--resolutions", nargs="+", type=int, default=[256, 512])
    b.add_argument("--formats", nargs="+", default=[".ply"], choices=[".ply", ".obj", ".vdb"])
    b.add_argument("--out", help="write the page here (.md)")
    b.add_argument("--readme", nargs="+", default=[], help="also rewrite the bake section of these pages")
    b.add_argument("--timeout", type=float, default=900, help="seconds per bake before it is given up")
    return b


def run(args) -> int:
    from ...core import meshing
    from .. import bake_bench
    from ..page import publish_page
    out = check_output(args.out, (".md",), "--out")
    check_pages(args.readme, "a bake section")
    for res in args.resolutions:                       # as mesh checks its --resolution, before the first bake
        try:
            meshing.check_resolution(res)
        except meshing.BakeError as e:
            raise UsageError(f"--resolutions: {e}") from None
    rows = bake_bench.measure(args.scenes, args.resolutions, args.formats, args.timeout,
                              progress=lambda row: print(bake_bench.table([row]).splitlines()[-1], flush=True))
    device = next((r["device"] for r in rows if "device" in r), "")
    return publish_page("Baking the paper scenes", bake_bench.PAGE_INTRO, bake_bench.table(rows), "bake", out,
                        args.readme, device, "python -m addon " + shlex.join(args.argv))
