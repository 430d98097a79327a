"""python -m addon gallery: ground-truth pictures of the paper's scenes and their cost table."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from ...commands.common import UsageError, frame_size
from ...core.preset import PAPER_SCENES


def add_parser(sub):
    g = sub.add_parser("gallery", help="ground-truth pictures of the paper's scenes and their cost table")
    g.add_argument("--scenes", nargs="+", default=list(PAPER_SCENES))
    g.add_argument("--size", type=frame_size, default=(960, 540))
    g.add_argument("--out", default="docs/images")
    g.add_argument("--readme", help="rewrite this README's gallery section with the table")
    g.add_argument("--no-blender", action="store_true", help="skip the check through headless Blender")
    return g


def run(args) -> int:
    """The paper scenes' ground-truth pictures and the README table (through Blender and without)."""
    from ...core.fileio import check_folder
    from .. import gallery
    if args.readme and not Path(args.readme).is_file():
        raise UsageError(f"--readme {args.readme}: no such file (give the README, which has a gallery section)")
    check_folder(Path(args.out), "--out")
    loader = None
    if not args.no_blender:
        from ...blender import headless
        loader = headless.load_preset
    rows = gallery.gallery(Path(args.out), args.size, args.scenes, blender_loader=loader,
                           progress=lambda name: print(f"rendering {name} ...", file=sys.stderr))
    print(gallery.table(rows, args.size))
    if args.readme:
        command = "python -m addon gallery --size {}x{} --out {} --readme {}".format(*args.size, args.out, args.readme)
        prefix = os.path.relpath(args.out, Path(args.readme).parent).replace(os.sep, "/") + "/"
        gallery.update_readme(Path(args.readme), rows, args.size, prefix, command)
    failed = [r["scene"] for r in rows if not r["passed"]]
    if failed:
        print(f"error: checks failed for {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0
