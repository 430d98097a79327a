"""python -m addon micro: microbenchmarks of the GL driver."""
from __future__ import annotations

from ...commands.common import UsageError, check_output, frame_size


def add_parser(sub):
    mi = sub.add_parser("micro", help="microbenchmarks of the GL driver: branches, loops, uniform reads")
    mi.add_argument("--size", type=frame_size, default=(960, 540))
    mi.add_argument("--runs", type=int, default=4, help="timed runs per case (the fastest is kept)")
    mi.add_argument("--out", help="also write the table to this .md file")
    return mi


def run(args) -> int:
    from ...core.fileio import atomic_write_text
    from .. import micro
    from ...gpu.context import create_context, renderer_string
    out = check_output(args.out, (".md",), "--out")
    if args.runs < 1:
        raise UsageError(f"--runs {args.runs}: give 1 or more")
    ctx = create_context()
    device = renderer_string(ctx)          # before the cases: they make other contexts current
    text = micro.table(micro.run(args.size, args.runs, ctx), device, args.size)
    print(text)
    if out:
        atomic_write_text(out, f"# Driver microbenchmarks\n\n`python -m addon micro --out {args.out}`\n\n{text}\n")
    return 0
