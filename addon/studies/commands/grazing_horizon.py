"""python -m addon grazing-horizon: the stress case sunk_spheres with an instanced program's primary
rays on their tile's lists alone and with the cells' lists after a budget (studies/grazing_horizon.py,
docs/grazing_horizon.md)."""
from __future__ import annotations

from .common import page_command

add_parser, run = page_command(
    "grazing-horizon", "a grazing horizon (issue 24, item 7): rays on the tile's lists alone and with the cells' "
    "lists after a budget", "grazing_horizon", "Grazing horizon (issue 24, item 7)")
