"""python -m addon render: a preset (or a .blend) to EXR or PNG, one frame or a range."""
from __future__ import annotations

from pathlib import Path

from .common import (UsageError, add_trace_options, apply_overrides, check_output, frame_size, make_folders,
                     scene_source, trace_settings, yes_no)


def add_parser(sub):
    r = sub.add_parser("render", help="render a preset to EXR or PNG")
    r.add_argument("--preset", required=True,
                   help="preset name (presets/NAME.json), path to a preset file, or a .blend file (its active scene)")
    r.add_argument("--blend", help="also save the Blender scene built from the preset to this .blend file")
    r.add_argument("--size", type=frame_size, help="WIDTHxHEIGHT (default: the preset's resolution)")
    r.add_argument("--out", required=True, help="output image, .exr (R G B A Z steps) or .png")
    r.add_argument("--stats", help="write the frame's stats JSON here (with --frames: #### names the frame; "
                                   "by default each frame's stats go beside its image, frame_0001.json)")
    r.add_argument("--frames", metavar="START-END[:STEP]",
                   help="render a frame range, one file per frame: --out names the frame with #### "
                        "(out/frame_####.exr); frames whose image exists are skipped")
    r.add_argument("--overwrite", nargs="?", const=True, default=False, type=yes_no, metavar="true|false",
                   help="with --frames: render frames whose image exists again (a farm template may pass "
                        "--overwrite=false)")
    r.add_argument("--no-blender", action="store_true", help="build the scene model directly, without bpy")
    r.add_argument("--enable-autoexec", nargs="?", const=True, default=False, type=yes_no, metavar="true|false",
                   help="trust a .blend's Python (drivers' expressions run unrestricted), as Blender's -y does; "
                        "without it a driver that needs it is an error")
    r.add_argument("--converged", action="store_true",
                   help="the converged image every error is measured against (sphere, 16 spp, hit threshold 0.01 "
                        "of the footprint, 4096 steps), whatever --method and --spp say")
    add_trace_options(r)
    return r


def run(args) -> int:
    from ..core.fileio import atomic_write_text
    from ..core.frame_range import frame_path, has_frame_chars
    from ..core.imagefile import write_frame
    from ..gpu.renderer import Renderer
    from ..gpu.sequence import render_sequence
    frames, out, stats_path = _frame_outputs(args)
    if args.blend:
        check_output(args.blend, (".blend",), "--blend")
    source = scene_source(args)
    settings = trace_settings(args, source.blend)
    if args.converged:
        from ..gpu.settings import CONVERGED_SPP, converged
        settings = converged()

    def pose(f):
        scene = apply_overrides(source.pose(f), args)
        return scene.with_render(spp=CONVERGED_SPP) if args.converged else scene
    renderer = Renderer()
    if args.size:
        renderer.check_frame_size(args.size)   # before any work: a frame the driver cannot hold
    if frames is not None:
        make_folders(out, stats_path)      # as Blender's render output makes them, once all else is checked
        seq = render_sequence(frames, out, pose, settings, renderer, size=args.size, overwrite=args.overwrite,
                              stats_pattern=stats_path, log=print)
        print(seq.summary())
        return 0
    if has_frame_chars(out):
        out = frame_path(out, source.current)
        stats_path = frame_path(stats_path, source.current) if stats_path and has_frame_chars(stats_path) else stats_path
    frame = renderer.render(pose(source.current), settings, size=args.size)
    write_frame(out, frame)
    if stats_path:
        atomic_write_text(stats_path, frame.stats_json() + "\n")
    st = frame.stats
    print(f"{st.method} {st.width}x{st.height} spp {st.spp}: {st.frame_ms:.1f} ms, "
          f"{st.steps_per_pixel:.2f} steps/px -> {out}")
    return 0


def _frame_outputs(args) -> tuple[tuple[int, ...] | None, Path, Path | None]:
    """--frames, --out and --stats checked together: a range needs #### in --out (and in --stats, if
    given) and makes --out's folder if it is missing, as Blender's render output does; without
    --frames a #### in --out names the current frame."""
    from ..core.frame_range import FrameRangeError, has_frame_chars, parse_frames
    frames = None
    if args.frames is not None:
        try:
            frames = parse_frames(args.frames)
        except FrameRangeError as e:
            raise UsageError(str(e)) from None
        for flag, path in (("--out", args.out), ("--stats", args.stats)):
            p = Path(path) if path is not None else None
            if p is not None and not has_frame_chars(p):
                raise UsageError(f"{flag} {p}: a frame range needs #### in the file name for the frame "
                                 f"number, e.g. {p.with_name(p.stem + '_####' + p.suffix)}")
    elif args.overwrite:
        raise UsageError("--overwrite: only a frame range (--frames) skips frames that exist")
    if args.enable_autoexec and args.no_blender:
        raise UsageError("--enable-autoexec: a .blend's Python runs in Blender; drop --no-blender")
    made = frames is not None
    return (frames, check_output(args.out, (".exr", ".png"), "--out", folder_made=made),
            check_output(args.stats, (".json",), "--stats", folder_made=made))
