"""python -m addon frames-bench: what a farm task pays besides its frames, per chunk size
(studies/frames_bench.py, docs/frames.md, the README's frames section)."""
from __future__ import annotations

import shlex

from ...commands.common import DEFAULT_METHOD, UsageError, check_output, check_pages, frame_size
from ...gpu import methods


def _size_text(text: str) -> str:
    """WIDTHxHEIGHT, checked as --size is everywhere, kept as text: the tasks' commands take it so."""
    return "{}x{}".format(*frame_size(text))


def add_parser(sub):
    f = sub.add_parser("frames-bench", help="a frame range rendered as a farm renders it, per chunk size: each "
                                            "task's start-up against its frames")
    f.add_argument("--frames", type=int, default=12)
    f.add_argument("--chunks", nargs="+", type=int, default=[1, 2, 4, 12])
    f.add_argument("--size", type=_size_text, default="960x540")
    f.add_argument("--method", default=DEFAULT_METHOD, choices=methods.available())
    f.add_argument("--out", help="write the page here (.md)")
    f.add_argument("--readme", nargs="+", default=[], help="also rewrite the frames section of these pages")
    return f


def run(args) -> int:
    from .. import frames_bench
    from ..page import publish_page
    out = check_output(args.out, (".md",), "--out")
    check_pages(args.readme, "a frames section")
    if args.frames < 1 or any(c < 1 for c in args.chunks):
        raise UsageError("--frames and --chunks: give 1 or more")
    rows = frames_bench.measure(args.frames, args.chunks, args.size, args.method, blender_rows=(True, False))
    return publish_page("Frame ranges on a farm: chunk size", frames_bench.page_intro(args), frames_bench.table(rows),
                        "frames", out, args.readme, rows[0]["device"], "python -m addon " + shlex.join(args.argv))
