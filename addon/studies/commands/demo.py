"""python -m addon demo: what `make demo` runs."""
from __future__ import annotations

import json
import math
from pathlib import Path

from ...commands.common import DEFAULT_METHOD, frame_size, load_scene, render_flags

WARM_RUNS = 3


def add_parser(sub):
    d = sub.add_parser("demo", help="what `make demo` runs")
    d.add_argument("--preset", default="primitives")
    d.add_argument("--size", type=frame_size)
    d.add_argument("--out-dir", default="out")
    d.add_argument("--method", default=DEFAULT_METHOD)
    d.set_defaults(**{fd.name: None for fd in render_flags()})
    return d


def run(args) -> int:
    """preset -> headless Blender -> accelerated render; PSNR against the ground truth. Frames are timed
    warm: the first frame of a program also compiles it and builds the driver's variants."""
    import statistics
    from ...core.fileio import atomic_write_text
    from ...core.imagefile import write_exr, write_png
    from .. import plots
    from ...eval.metrics import compare_frames
    from ...gpu.renderer import Renderer
    from ...gpu.settings import ground_truth, method_defaults
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    args.no_blender = False
    args.blend = None
    scene = load_scene(args)
    size = args.size or scene.render.size
    r = Renderer()

    def timed(settings):
        first = r.render(scene, settings, size=size)
        warm = [r.render(scene, settings, size=size) for _ in range(WARM_RUNS)]
        return (first.stats.frame_ms, first.stats.compile_ms, statistics.median(f.stats.frame_ms for f in warm),
                warm[-1])
    cold_test, compile_test, warm_test, test = timed(method_defaults(args.method))
    cold_ref, _, warm_ref, ref = timed(ground_truth())
    write_png(out_dir / "demo.png", test.rgba)
    write_exr(out_dir / "demo.exr", test.rgba, test.depth, test.steps)
    m = compare_frames(ref, test)
    plots.comparison(ref, test, out_dir / "demo_compare.png",
                     f"{scene.name}, {size[0]}x{size[1]}: ground truth, {args.method}, FLIP error, evaluations per pixel")
    stats = dict(test.stats.to_dict(), ground_truth=ref.stats.to_dict(), metrics=m, warm_frame_ms=warm_test, first_frame_ms=cold_test,
                 ground_truth_warm_frame_ms=warm_ref, ground_truth_first_frame_ms=cold_ref)
    atomic_write_text(out_dir / "demo.json", json.dumps(stats, indent=2, default=str) + "\n")
    st = test.stats
    psnr = "inf" if math.isinf(m["psnr"]) else f"{m['psnr']:.1f}"
    print(f"{st.method} {st.width}x{st.height}: {warm_test:.0f} ms a warm frame ({cold_test:.0f} ms the first, "
          f"after a {compile_test / 1e3:.1f} s compile), {warm_ref / warm_test:.2f}x faster than sphere ({warm_ref:.0f} ms; "
          f"first frames {cold_ref / cold_test:.2f}x), {st.steps_per_pixel:.1f} steps/px "
          f"({ref.stats.steps_per_pixel / st.steps_per_pixel:.2f}x fewer than sphere), PSNR {psnr} dB vs sphere "
          f"[{st.device}] -> {out_dir}/demo.png, demo.exr, demo_compare.png")
    return 0
