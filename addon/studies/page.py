"""A measurement's page: its title, the command that made it and the machine, what it measures and
its table, written to a Markdown file and its table into the README's section (bake_bench,
frames_bench; the one-table pages are studies/commands/common.py's page_command)."""
from __future__ import annotations

from pathlib import Path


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
