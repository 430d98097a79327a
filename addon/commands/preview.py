"""python -m addon preview: the add-on's own preview image, made by its operators in headless Blender."""
from __future__ import annotations

from ..gpu import methods
from .common import DEFAULT_METHOD, check_output, frame_size


def add_parser(sub):
    pv = sub.add_parser("preview", help="the add-on's preview image, made by its operators in headless Blender")
    pv.add_argument("--preset", required=True)
    pv.add_argument("--size", type=frame_size)
    pv.add_argument("--method", default=DEFAULT_METHOD, choices=methods.offered())
    pv.add_argument("--out", required=True, help="a .png file")
    return pv


def run(args) -> int:
    """The add-on's own preview in headless Blender: sdf.load_preset, sdf.preview_toggle, the image out."""
    out = check_output(args.out, (".png",), "--out")
    from ..blender import headless
    st = headless.operator_preview(args.preset, out, args.size, args.method)
    print(f"SDF Preview {st['width']}x{st['height']} ({st['method']}): {st['frame_ms']:.0f} ms, "
          f"{st['steps_per_pixel']:.1f} evaluations/px, {st['program_compiles']} programs compiled -> {out}")
    return 0
