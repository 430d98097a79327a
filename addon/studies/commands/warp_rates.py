"""python -m addon warp-rates: where steep twists and bends stop rendering alike (studies/warp_rates.py,
docs/warp_rates.md)."""
from __future__ import annotations

from .common import page_command

add_parser, run = page_command(
    "warp-rates", "where steep twists and bends stop rendering alike (issue 24, item 8)", "warp_rates",
    "Twist and bend rates (issue 24, item 8)", size="128x72")
