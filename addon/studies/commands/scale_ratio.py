"""python -m addon scale-ratio: how far an object's scale may be stretched on one axis before its
field stops being one a sphere tracer can render (studies/scale_ratio.py, docs/scale_ratio.md)."""
from __future__ import annotations

from ...commands.common import check_output, frame_size


def add_parser(sub):
    s = sub.add_parser("scale-ratio", help="uneven scale (issue 24, item 8): each method's depth against the "
                                           "analytic one, per squash ratio")
    s.add_argument("--size", type=frame_size, default=(160, 90), help="frame size (default 160x90)")
    s.add_argument("--out", help="write the table to this Markdown file")
    return s


def run(args) -> int:
    from .. import scale_ratio
    out = check_output(args.out, (".md",), "--out")
    text = scale_ratio.table(scale_ratio.measure(args.size))
    print(text)
    if out:
        from ...core.fileio import atomic_write_text
        atomic_write_text(out, scale_ratio.page("python -m addon scale-ratio --size {}x{} --out {}".format(
            *args.size, args.out), text))
    return 0
