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


def replace_sections(paths, sections: dict) -> None:
    """Rewrite, in each Markdown file, every one of `sections` it has markers for (the README holds
    the headline, a docs page the long tables); a section's text, or a function of the page's path
    for text that links from it. A file holding none of them is an error: a wrong path, or markers
    not added yet."""
    for path in paths:
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise OutputError(f"{path}: cannot read it to rewrite its sections: {e.strerror}") from None
        present = [name for name in sections if f"<!-- {name}:begin -->" in text]
        if not present:
            some = ", ".join(list(sections)[:3])
            raise OutputError(f"{path}: none of this command's sections ({some}, ...); add the lines "
                              f"<!-- NAME:begin --> and <!-- NAME:end --> where one should go")
        for name in present:
            content = sections[name]
            replace_section(path, name, content(path) if callable(content) else content)


def link(target, page) -> str:
    """The path of `target` as a Markdown link written in `page` (relative to the page's folder)."""
    import os
    return os.path.relpath(Path(target).resolve(), Path(page).resolve().parent).replace(os.sep, "/")
