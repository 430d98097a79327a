"""The command line of the one-table measurements (filtering, shadow_budget): a size, an optional
Markdown page to write, the command that made it quoted above the table."""
from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Callable


def main(prog: str, doc: str, title: str, body: Callable[[argparse.Namespace, tuple[int, int]], str],
         add_arguments: Callable[[argparse.ArgumentParser], None] = lambda ap: None, argv=None,
         with_doc: bool = False) -> int:
    """Parse `argv`, print `body(args, size)` under the command that made it and write it to --out
    (with the title, and the module's explanation if `with_doc`)."""
    ap = argparse.ArgumentParser(prog=f"python -m {prog}", description=doc.splitlines()[0])
    ap.add_argument("--size", default="480x270")
    add_arguments(ap)
    ap.add_argument("--out", help="write the table to this Markdown file")
    argv = list(sys.argv[1:] if argv is None else argv)
    args = ap.parse_args(argv)
    w, h = (int(v) for v in args.size.lower().split("x"))
    text = f"`python -m {prog} {shlex.join(argv)}`: {body(args, (w, h))}"
    print(text, end="")
    if args.out:
        from ..core.fileio import atomic_write_text
        intro = doc.split("\n\n", 1)[1] + "\n" if with_doc else ""
        atomic_write_text(Path(args.out), f"# {title}\n\n{intro}{text}")
    return 0
