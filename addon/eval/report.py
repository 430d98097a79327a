"""Markdown tables, and generated sections of the README between marker comments.

A section is `<!-- NAME:begin -->` ... `<!-- NAME:end -->`; commands rewrite it whole, so
results in the README are regenerated, never edited by hand.
"""
from __future__ import annotations

import re
from pathlib import Path

from ..core.errors import OutputError
from ..core.fileio import atomic_write_text


def markdown_table(header: list[str], rows: list[list]) -> str:
    def cell(v):
        return str(v).replace("|", "\\|")
    lines = ["| " + " | ".join(cell(h) for h in header) + " |",
             "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return "\n".join(lines)


def replace_section(path: Path, name: str, content: str) -> None:
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    pattern = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.S)
    if not pattern.search(text):
        raise OutputError(f"{path}: no section '{name}' (add the lines {begin} and {end})")
    new = pattern.sub(lambda m: f"{begin}\n{content.rstrip()}\n{end}", text)
    atomic_write_text(path, new)
