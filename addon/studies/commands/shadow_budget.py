"""python -m addon shadow-budget: where skipping's shadow-ray evaluations go, and how far the
pre-pass could take them (studies/shadow_budget.py, docs/shadow_budget.md)."""
from __future__ import annotations

from .common import page_command

add_parser, run = page_command(
    "shadow-budget", "where skipping's shadow-ray evaluations go, and how far the pre-pass could take them",
    "shadow_budget", "Where the shadow evaluations go",
    lambda p: p.add_argument("--lowres-factor", type=int, nargs="+", default=[4],
                             help="the pre-pass's resolution divisors to measure (one table each)"),
    with_doc=True)
