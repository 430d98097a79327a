"""python -m addon instanced-choices: the measurements behind two choices of instanced programs
(studies/instanced_choices.py, docs/instanced_choices.md)."""
from __future__ import annotations

from .common import page_command

add_parser, run = page_command(
    "instanced-choices", "the measurements behind two choices of instanced programs: which region lists, and "
    "whether kinds of one family share a shape", "instanced_choices", "Instanced programs: two choices measured",
    with_doc=True)
