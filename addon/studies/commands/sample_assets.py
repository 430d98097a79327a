"""python -m addon sample-assets: (re)write the sampled kinds' default files in presets/assets
(studies/sample_assets.py)."""
from __future__ import annotations


def add_parser(sub):
    return sub.add_parser("sample-assets", help="write the sampled kinds' default files (presets/assets: a pebble "
                                                "as a PLY mesh and an OpenVDB level set, the rock)")


def run(args) -> int:
    from .. import sample_assets
    for p in sample_assets.make():
        print(p, p.stat().st_size)
    return 0
