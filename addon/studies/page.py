"""The command line of the one-table measurements (filtering, shadow_budget, ...): a size, an optional
Markdown page to write, the command that made it quoted above the table."""
from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Callable


def main(prog: str, doc: str, title: str, body: Callable[[argparse.Namespace, tuple[int, int]], str],
         add_arguments: Callable[[argparse.ArgumentParser], None] = lambda ap: None, argv=None,
         with_doc: bool = False, size: str = "480x270") -> int:
    """Parse `argv`, print `body(args, size)` under the command that made it and write it to --out
    (with the title, and the module's explanation if `with_doc`)."""
    ap = argparse.ArgumentParser(prog=f"python -m {prog}", description=doc.splitlines()[0])
    ap.add_argument("--size", default=size)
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


def publish_page(title: str, intro: str, text: str, section: str, out, readmes, device: str, command: str) -> int:
    """A measurement's page (the title, the command and the machine, what it measures, the table)
    printed, written to `out` and its table into `readmes` (publish)."""
    import os
    page = f"# {title}\n\n`{command}` [{device}, {os.cpu_count()} cores]\n\n{intro}\n\n{text}\n"
    publish(page, text, section, out, readmes, device, command)
    print(page)
    return 0


def publish(page: str, table: str, section: str, out, readmes, device: str, command: str) -> None:
    """Write a measurement's page to `out` and its table, with the machine and the command that made
    it, into the `section` markers of each of `readmes`."""
    import os
    if out:
        from ..core.fileio import atomic_write_text
        atomic_write_text(Path(out), page)
    if readmes:
        from .report import link, replace_sections
        replace_sections(readmes, {section: lambda readme: (
            f"{table}\n\nOn {device}, {os.cpu_count()} cores; made by `{command}`"
            + (f" ([the page]({link(out, readme)}))." if out else "."))})
