"""python -m addon filtering: what the checker's footprint filter does to the error against the
converged image (studies/filtering.py, docs/filtering.md)."""
from __future__ import annotations

from .common import page_command

add_parser, run = page_command(
    "filtering", "what the checker's footprint filter does to the error against the converged image", "filtering",
    "The checker's footprint filter",
    lambda p: p.add_argument("--cache", help="a converged-image cache folder (e.g. docs/bench-480/converged)"))
