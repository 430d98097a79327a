"""python -m addon profile: where a frame's time goes."""
from __future__ import annotations

import shlex

from ...commands.common import (UsageError, add_trace_options, apply_overrides, check_output, frame_size, load_scene,
                               trace_settings)


def add_parser(sub):
    pr = sub.add_parser("profile", help="where a frame's time goes: the full pass with parts left out, side by side")
    pr.add_argument("--preset", required=True, help="preset name or path")
    pr.add_argument("--size", type=frame_size, default=(960, 540))
    pr.add_argument("--rounds", type=int, default=5, help="interleaved timed rounds (the fastest run is kept)")
    pr.add_argument("--out", help="also write the table to this .md file")
    add_trace_options(pr)
    pr.set_defaults(no_blender=True, blend=None)
    return pr


def run(args) -> int:
    from .. import profile
    if args.rounds < 1:
        raise UsageError(f"--rounds {args.rounds}: give 1 or more")
    from ...core.fileio import atomic_write_text
    out = check_output(args.out, (".md",), "--out")
    scene = apply_overrides(load_scene(args), args)
    rows = profile.profile(scene, trace_settings(args), args.size, args.rounds)
    text = (f"{scene.name}, {args.size[0]}x{args.size[1]}, {args.method}, spp {scene.render.spp}, "
            f"shadows {'on' if scene.render.shadows else 'off'}: the fastest of {args.rounds} interleaved runs "
            f"[{rows[0].device}]\n\n{profile.table(rows)}\n")
    print(text, end="")
    if out:
        atomic_write_text(out, f"`python -m addon {shlex.join(args.argv)}`\n\n{text}")
    return 0
