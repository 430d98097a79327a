"""What the studies' commands share: the command of a one-page measurement (filtering,
shadow_budget, ...), which takes a frame size and an optional Markdown page to write, and quotes
the command that made it above the table."""
from __future__ import annotations

import importlib
import shlex

from ...commands.common import check_output, frame_size


def page_command(name: str, help: str, study: str, title: str, add_arguments=lambda p: None,
                 with_doc: bool = False, size: str = "480x270"):
    """The `add_parser(sub)` and `run(args)` of the study `study` (addon/studies/STUDY.py), whose
    `page_body(args, size)` is the page's text: printed under the command that made it and written
    to --out under `title` (after the study's explanation, its docstring past the first paragraph,
    where `with_doc`). The study is imported when the command runs, not when the registry is built."""

    def add_parser(sub):
        p = sub.add_parser(name, help=help)
        p.add_argument("--size", type=frame_size, default=frame_size(size), help=f"frame size (default {size})")
        add_arguments(p)
        p.add_argument("--out", help="write the table to this Markdown file")
        return p

    def run(args) -> int:
        out = check_output(args.out, (".md",), "--out")        # before the measurement, not after it
        module = importlib.import_module(f"..{study}", __package__)
        text = f"`python -m addon {shlex.join(args.argv)}`: {module.page_body(args, args.size)}"
        print(text, end="")
        if out:
            from ...core.fileio import atomic_write_text
            intro = module.__doc__.split("\n\n", 1)[1] + "\n" if with_doc else ""
            atomic_write_text(out, f"# {title}\n\n{intro}{text}")
        return 0
    return add_parser, run
