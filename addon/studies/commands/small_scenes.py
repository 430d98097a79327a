"""python -m addon small-scenes: small scenes where a fixed cost is most of the frame, skipping
against sphere (studies/small_scenes.py, docs/small_scenes.md)."""
from __future__ import annotations

from .common import page_command

add_parser, run = page_command(
    "small-scenes", "small scenes where a fixed cost is most of the frame: is skipping still faster than sphere?",
    "small_scenes", "Small scenes: skipping against sphere", with_doc=True)
