"""The command line: python -m addon {render,compare,mesh,preview,demo,bench,stress,gallery} ...

Every user error is one line on stderr and exit code 2; outputs are written to a
temporary file and renamed, so a failure never leaves a half-written file.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import sys
from pathlib import Path

from .core.errors import SceneError, SDFError
from .gpu import methods

EXIT_USAGE = 2
DEFAULT_METHOD = methods.DEFAULT


class _Parser(argparse.ArgumentParser):
    """argparse, but a bad argument is one line (no usage dump) and exit code 2."""

    def error(self, message):
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(EXIT_USAGE)


class UsageError(SDFError):
    pass


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must be WIDTHxHEIGHT, e.g. 960x540, got '{text[:40]}'") from None
    if not (1 <= w <= 16384 and 1 <= h <= 16384):
        raise argparse.ArgumentTypeError(f"size {text[:40]}{'...' if len(text) > 40 else ''} is outside "
                                         f"1x1 .. 16384x16384")
    return w, h


def _yes_no(text: str) -> bool:
    v = text.strip().lower()
    if v in ("true", "yes", "1", "on"):
        return True
    if v in ("false", "no", "0", "off"):
        return False
    raise argparse.ArgumentTypeError(f"expected true or false, got '{text}'")


def _check_output(path: str | None, exts: tuple[str, ...], what: str, folder_made: bool = False) -> Path | None:
    """A path to write: its extension, and a writable folder (with `folder_made`, a missing folder
    is fine where it can be made: its nearest existing ancestor is checked)."""
    if path is None:
        return None
    p = Path(path)
    if p.suffix.lower() not in exts:
        raise UsageError(f"{what} {p}: unsupported extension '{p.suffix}'; use {' or '.join(exts)}")
    parent = p.parent if str(p.parent) else Path(".")
    if folder_made:
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
    if not parent.is_dir():
        raise UsageError(f"{what} {p}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise UsageError(f"{what} {p}: the folder {parent} is not writable")
    if p.is_dir():
        raise UsageError(f"{what} {p}: is a folder")
    return p


def _add_trace_options(ap: argparse.ArgumentParser) -> None:
    from .gpu import methods
    from .gpu.settings import TraceSettings
    ap.add_argument("--method", default=DEFAULT_METHOD, choices=methods.available(),
                    help=f"{TraceSettings.spec('method').help} (default: {DEFAULT_METHOD})")
    ap.add_argument("--spp", type=int, choices=(1, 4, 16), help="samples per pixel (default: the preset's)")
    sh = ap.add_mutually_exclusive_group()
    sh.add_argument("--shadows", dest="shadows", action="store_true", default=None, help="soft shadows on")
    sh.add_argument("--no-shadows", dest="shadows", action="store_false", help="soft shadows off")
    groups = {"main": ap, "skipping": ap.add_argument_group("skipping (the paper's method)")}
    for name in _cli_settings():
        spec, kind = TraceSettings.spec(name), TraceSettings.type_of(name)
        flag = "--" + name.replace("_", "-")
        default = getattr(TraceSettings(), name)
        if kind is bool and default:
            groups[spec.cli].add_argument("--no-" + flag[2:], dest=name, action="store_false", default=None,
                                          help=f"turn off {spec.help}")
        elif kind is bool:
            groups[spec.cli].add_argument(flag, dest=name, action="store_true", default=None, help=spec.help)
        else:
            unit = f" {spec.unit}" if spec.unit else ""
            num = lambda v: str(int(v)) if float(v).is_integer() and abs(v) < 1e7 else f"{v:g}"  # noqa: E731
            rng = f", {num(spec.min)} to {num(spec.max)}" if spec.min is not None and spec.max is not None else ""
            groups[spec.cli].add_argument(flag, dest=name, type=kind, choices=spec.choices or None,
                                          help=f"{spec.help} (default {default}{unit}{rng})")


def _cli_settings() -> tuple[str, ...]:
    """The tracer settings the command line offers (their Spec says where)."""
    from .gpu.settings import TraceSettings
    return tuple(n for n in TraceSettings.field_names() if TraceSettings.spec(n).cli)


def _settings(args, blend=None):
    """--method's defaults (or, for a .blend, its panel's settings with --method), then the flags."""
    from .gpu.settings import method_defaults
    if blend is not None:
        from .blender.preview import trace_settings_for
        base = trace_settings_for(blend, args.method)
    else:
        base = method_defaults(args.method)
    changes = {}
    for key in _cli_settings():
        v = getattr(args, key, None)
        if v is not None:
            changes[key] = v
    return base.with_(**changes) if changes else base.validated()


def _require_bpy():
    try:
        from .blender import headless  # noqa: F401  (imports bpy)
    except ImportError as e:
        raise UsageError(f"Blender's bpy module is not importable ({e}); run `make venv`") from None


def _load_scene(args):
    """The scene model at its current frame (the frame a preset starts at, a .blend's current frame)."""
    source = _scene_source(args)
    return source.pose(source.current)


class _Source:
    """Where frames come from: `pose(frame)` gives the scene model at a frame; `current` is the
    scene's current frame; `blend` the Blender scene, when there is one."""

    def __init__(self, pose, current: int, blend=None):
        self.pose, self.current, self.blend = pose, current, blend


def _scene_source(args) -> _Source:
    from .core import animation, preset
    is_blend = str(args.preset).lower().endswith(".blend")
    if args.no_blender:
        if is_blend:
            raise UsageError(f"--preset {args.preset}: a .blend file needs Blender; drop --no-blender")
        model = preset.load(args.preset)
        return _Source(lambda f: animation.pose(model, f), model.render.frame_start)
    try:
        from .blender import headless
        from .blender.extract import read_scene
    except ImportError as e:
        raise UsageError(f"Blender's bpy module is not importable ({e}); run `make venv`, or pass --no-blender") from None
    scene = headless.open_scene(args.preset, trust_python=getattr(args, "enable_autoexec", False))
    if args.blend:
        headless.save_blend(args.blend)
    return _Source(lambda f: read_scene(scene, frame=f), int(scene.frame_current), scene if is_blend else None)


def _apply_overrides(scene, args):
    changes = {}
    if args.spp is not None:
        changes["spp"] = args.spp
    if args.shadows is not None:
        changes["shadows"] = args.shadows
    return scene.with_render(**changes) if changes else scene


def _frame_outputs(args) -> tuple[tuple[int, ...] | None, Path, Path | None]:
    """--frames, --out and --stats checked together: a range needs #### in --out (and in --stats, if
    given) and makes --out's folder if it is missing, as Blender's render output does; without
    --frames a #### in --out names the current frame."""
    from .core.frame_range import FrameRangeError, has_frame_chars, parse_frames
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
    return (frames, _check_output(args.out, (".exr", ".png"), "--out", folder_made=made),
            _check_output(args.stats, (".json",), "--stats", folder_made=made))


def _make_folders(*paths) -> None:
    for path in paths:
        if path is not None and not path.parent.exists():
            try:
                path.parent.mkdir(parents=True)
            except OSError as e:
                raise UsageError(f"{path}: cannot make the folder {path.parent}: {e.strerror}") from None


def cmd_render(args) -> int:
    from .core.fileio import atomic_write_text
    from .core.frame_range import frame_path, has_frame_chars
    from .core.imagefile import write_frame
    from .gpu.renderer import Renderer
    from .gpu.sequence import render_sequence
    frames, out, stats_path = _frame_outputs(args)
    if args.blend:
        _check_output(args.blend, (".blend",), "--blend")
    source = _scene_source(args)
    settings = _settings(args, source.blend)
    if args.converged:
        from .gpu.settings import CONVERGED_SPP, converged
        settings = converged()

    def pose(f):
        scene = _apply_overrides(source.pose(f), args)
        return scene.with_render(spp=CONVERGED_SPP) if args.converged else scene
    renderer = Renderer()
    if args.size:
        renderer.check_frame_size(args.size)   # before any work: a frame the driver cannot hold
    if frames is not None:
        _make_folders(out, stats_path)      # as Blender's render output makes them, once all else is checked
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


def cmd_mesh(args) -> int:
    """Bake the field: a coloured mesh (.ply, .obj) or an OpenVDB level set (.vdb)."""
    from .core import meshing
    from .gpu.sampling import bake_to_file
    out = _check_output(args.out, (".ply", ".obj", ".vdb"), "--out")
    try:
        meshing.check_resolution(args.resolution)
    except meshing.BakeError as e:
        raise UsageError(f"--resolution: {e}") from None
    if args.blender:
        _require_bpy()
        from .blender import headless
        scene = headless.load_preset(args.preset)
    else:
        from .core import preset
        scene = preset.load(args.preset)
    meshing.grid_for(scene, args.resolution)          # an empty or unbounded tree is one line, before the GL work
    bake = bake_to_file(scene, args.resolution, out)
    st = bake.stats
    what = (f"{st['vertices']} vertices, {st['faces']} faces" if bake.mesh is not None
            else f"{st['active_voxels']} active voxels")
    print(f"{scene.name} at {args.resolution} voxels across (voxel {st['voxel']:.4g} m): {what}, "
          f"{st['evaluations']} field evaluations, {st['total_s']:.2f} s ({st['field_s']:.2f} s evaluating)"
          f"{', clipped to the bounded parts' if st['clipped'] else ''} -> {out}")
    return 0


def cmd_compare(args) -> int:
    from .core.imagefile import read_image
    from .eval.metrics import compare
    ref = read_image(args.ref)
    test = read_image(args.test)
    if ref["rgb"].shape != test["rgb"].shape:
        raise UsageError(f"{args.test}: size {test['rgb'].shape[1]}x{test['rgb'].shape[0]} differs from "
                         f"{args.ref}: {ref['rgb'].shape[1]}x{ref['rgb'].shape[0]}")
    m = compare(ref["rgb"], test["rgb"], ref.get("Z"), test.get("Z"))
    conv = None
    if args.converged:
        from .eval.metrics import display, flip, psnr, ssim
        c = read_image(args.converged)
        if c["rgb"].shape != ref["rgb"].shape:
            raise UsageError(f"--converged {args.converged}: size {c['rgb'].shape[1]}x{c['rgb'].shape[0]} differs "
                             f"from {args.ref}: {ref['rgb'].shape[1]}x{ref['rgb'].shape[0]}")
        a = display(c["rgb"])
        conv = {}
        for name, img in (("ref", ref), ("test", test)):
            b = display(img["rgb"])
            conv[name] = {"psnr": psnr(a, b), "ssim": ssim(a, b), "flip": flip(a, b)}
        conv["added_psnr_db"] = conv["ref"]["psnr"] - conv["test"]["psnr"]
        conv["added_flip"] = (conv["test"]["flip"] - conv["ref"]["flip"]) / max(conv["ref"]["flip"], 1e-12)
    if args.json:
        def clean(d):
            return {k: (clean(v) if isinstance(v, dict) else None if isinstance(v, float) and math.isinf(v) else v)
                    for k, v in d.items()}
        print(json.dumps(clean(m) | {"psnr_infinite": math.isinf(m["psnr"])}
                         | ({"converged": clean(conv)} if conv else {}), indent=2))
    else:
        psnr = "inf" if math.isinf(m["psnr"]) else f"{m['psnr']:.2f}"
        line = f"PSNR {psnr} dB  SSIM {m['ssim']:.5f}  FLIP {m['flip']:.6f}"
        if "missed_pixels" in m:
            line += f"  missed {m['missed_pixels']} px ({100 * m['missed_fraction']:.4f}%)"
        else:
            line += "  missed: n/a (needs EXR files with Z)"
        print(line)
        if conv:
            print(f"against {args.converged}: REF PSNR {conv['ref']['psnr']:.2f} dB FLIP {conv['ref']['flip']:.5f}, "
                  f"TEST PSNR {conv['test']['psnr']:.2f} dB FLIP {conv['test']['flip']:.5f}; TEST adds "
                  f"{conv['added_psnr_db']:+.2f} dB and {100 * conv['added_flip']:+.1f} % FLIP over REF")
    return 0


def cmd_preview(args) -> int:
    """The add-on's own preview in headless Blender: sdf.load_preset, sdf.preview_toggle, the image out."""
    out = _check_output(args.out, (".png",), "--out")
    from .blender import headless
    st = headless.operator_preview(args.preset, out, args.size, args.method)
    print(f"SDF Preview {st['width']}x{st['height']} ({st['method']}): {st['frame_ms']:.0f} ms, "
          f"{st['steps_per_pixel']:.1f} evaluations/px, {st['program_compiles']} programs compiled -> {out}")
    return 0


def cmd_demo(args) -> int:
    """preset -> headless Blender -> accelerated render; PSNR against the ground truth. Frames are timed
    warm: the first frame of a program also compiles it and builds the driver's variants."""
    import statistics
    from .core.fileio import atomic_write_text
    from .core.imagefile import write_exr, write_png
    from .eval import plots
    from .eval.metrics import compare_frames
    from .gpu.renderer import Renderer
    from .gpu.settings import ground_truth, method_defaults
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    args.no_blender = False
    args.blend = None
    scene = _load_scene(args)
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


WARM_RUNS = 3


def cmd_gallery(args) -> int:
    """The paper scenes' ground-truth pictures and the README table (through Blender and without)."""
    from .core.fileio import check_folder
    from .eval import gallery
    if args.readme and not Path(args.readme).is_file():
        raise UsageError(f"--readme {args.readme}: no such file (give the README, which has a gallery section)")
    check_folder(Path(args.out), "--out")
    loader = None
    if not args.no_blender:
        from .blender import headless
        loader = headless.load_preset
    rows = gallery.gallery(Path(args.out), args.size, args.scenes, blender_loader=loader,
                           progress=lambda name: print(f"rendering {name} ...", file=sys.stderr))
    print(gallery.table(rows, args.size))
    if args.readme:
        command = "python -m addon gallery --size {}x{} --out {} --readme {}".format(*args.size, args.out, args.readme)
        prefix = os.path.relpath(args.out, Path(args.readme).parent).replace(os.sep, "/") + "/"
        gallery.update_readme(Path(args.readme), rows, args.size, prefix, command)
    failed = [r["scene"] for r in rows if not r["passed"]]
    if failed:
        print(f"error: checks failed for {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def cmd_profile(args) -> int:
    from .eval import profile
    if args.rounds < 1:
        raise UsageError(f"--rounds {args.rounds}: give 1 or more")
    from .core.fileio import atomic_write_text
    out = _check_output(args.out, (".md",), "--out")
    scene = _apply_overrides(_load_scene(args), args)
    rows = profile.profile(scene, _settings(args), args.size, args.rounds)
    text = (f"{scene.name}, {args.size[0]}x{args.size[1]}, {args.method}, spp {scene.render.spp}, "
            f"shadows {'on' if scene.render.shadows else 'off'}: the fastest of {args.rounds} interleaved runs "
            f"[{rows[0].device}]\n\n{profile.table(rows)}\n")
    print(text, end="")
    if out:
        atomic_write_text(out, f"`python -m addon {shlex.join(args.argv)}`\n\n{text}")
    return 0


def cmd_micro(args) -> int:
    from .core.fileio import atomic_write_text
    from .eval import micro
    from .gpu.context import create_context, renderer_string
    out = _check_output(args.out, (".md",), "--out")
    if args.runs < 1:
        raise UsageError(f"--runs {args.runs}: give 1 or more")
    ctx = create_context()
    device = renderer_string(ctx)          # before the cases: they make other contexts current
    text = micro.table(micro.run(args.size, args.runs, ctx), device, args.size)
    print(text)
    if out:
        atomic_write_text(out, f"# Driver microbenchmarks\n\n`python -m addon micro --out {args.out}`\n\n{text}\n")
    return 0


def cmd_latency(args) -> int:
    """Edit latency of the live preview (needs bpy: the interface's own code, headless)."""
    import json as _json

    from .core.fileio import atomic_write_text
    from .eval import latency
    from .eval.report import replace_sections
    if args.edits < 1:
        raise UsageError(f"--edits {args.edits}: give 1 or more")
    for page in args.readme or ():
        if not Path(page).is_file():
            raise UsageError(f"--readme {page}: no such file (give the README or a docs page with latency sections)")
    out = Path(args.out)
    if not out.parent.is_dir():
        raise UsageError(f"--out {out}: the folder {out.parent} does not exist")
    for name in args.scenes:
        if name != latency.GRID_NAME:
            from .core import preset
            preset.resolve(name)
    _require_bpy()
    from .blender.latency import measure
    rows = measure(args.scenes, args.size, args.spp, args.edits, grid_size=args.grid_size)
    out.mkdir(parents=True, exist_ok=True)
    command = f"python -m addon {shlex.join(args.argv)}"
    atomic_write_text(out / "results.json", _json.dumps({"command": command, "rows": rows}, indent=1) + "\n")
    text = (f"`{command}` [{rows[0]['device'] if rows else ''}]: the median of {args.edits} edits each moving one "
            f"empty; CPU times are the threads' own (time.thread_time), the rest wall-clock:\n\n"
            f"{latency.table(rows)}\n")
    atomic_write_text(out / "results.md", "# Edit latency of the live preview\n\n" + text)
    print(text, end="")
    if args.readme:
        replace_sections(args.readme, {"latency": text,
                                       "latency-summary": lambda page: latency.summary(rows, out / "results.md", page,
                                                                                       command)})
    return 0


def cmd_bench(args) -> int:
    if args.scaling:
        return cmd_bench_scaling(args)
    if args.grids:
        return cmd_bench_grids(args)
    args.size = args.size or (960, 540)
    from .eval import bench
    out = Path(args.out)
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"--out {out}: the folder {parent} does not exist")
    for page in args.readme or ():          # a wrong page is one line now, not after the run
        if not Path(page).is_file():
            raise UsageError(f"--readme {page}: no such file (give the README or a docs page with bench sections)")
    if args.tables_from:
        rows, meta, timings = [], None, []
        for path in args.tables_from:          # several runs' rows merge (e.g. spp 4 run apart)
            more, m = bench.load_json(Path(path))
            rows += more
            timings.append(bench.timing_note(m))
            meta = m if meta is None else dict(meta, command=f"{meta['command']}` and `{m['command']}",
                                                spp=None, shadows=None)
        if len(timings) > 1:
            meta["timing"] = "; ".join(f"run {i + 1}: {t}" for i, t in enumerate(timings))
        out.mkdir(parents=True, exist_ok=True)
        figures = sorted(out.glob("steps_*.png")) + sorted(out.glob("flip_*.png"))
        _bench_report(rows, meta, out, figures, args.readme)
        return 0
    from .core import preset
    configs = [bench.parse_config(m) for m in args.methods]
    if args.ablation:
        configs += bench.ablation_configs()
    if args.sweeps:
        configs += bench.sweep_configs()
    for name in args.scenes:          # a bad scene is one line now, not after an hour of rendering
        preset.load(name)
    shadow_modes = tuple({"off": False, "on": True}[s] for s in args.shadows)
    out.mkdir(parents=True, exist_ok=True)
    command = "python -m addon " + shlex.join(args.argv) if args.command_line is None else args.command_line
    meta = {"command": command, "size": list(args.size), "repeats": args.repeats, "warmup": args.warmup,
            "spp": list(args.spp), "shadows": list(shadow_modes), "compile_run": "full size",
            "rounds": True, "statistic": "fastest"}
    earlier = _earlier_rows(args, out / "results.json")
    same = [list(args.size), [None, None]]
    done = [r for r in earlier if [r.get("width"), r.get("height")] in same]
    others = [r for r in earlier if [r.get("width"), r.get("height")] not in same]   # kept as they are
    if done:
        meta["resumed"] = True
    progress = bench.Progress(bench.count_frames(configs, args.scenes, args.spp, shadow_modes) - len(done))
    figures = bench.FigureCollector(args.spp[0], shadow_modes[0], store=out / "figure-data", size=args.size)
    # every new row is written at once: an interrupted run keeps what it measured (and --resume goes on)
    from .eval.converged import ConvergedCache
    cache = None if args.no_converged else ConvergedCache(Path(args.converged_cache) if args.converged_cache
                                                          else out / "converged")
    if cache is not None:
        meta["converged"] = "sphere, 16 spp, hit threshold 0.01 of the footprint, 4096 steps (1024 shadow steps)"
    rows = bench.run(configs, args.scenes, args.size, tuple(args.spp), shadow_modes, args.repeats, args.warmup,
                     progress=progress, on_frame=figures, done=done, converged_cache=cache,
                     on_row=lambda rows: bench.save_json(others + rows, out / "results.json", meta))
    progress.close()
    written = figures.write(out, rows)
    bench.save_json(others + rows, out / "results.json", meta)
    _bench_report(rows, meta, out, written, args.readme)
    return 0


def _earlier_rows(args, results: Path) -> list[dict]:
    """The rows an earlier run left in `results` (every size): refused without --resume or
    --overwrite, so that running the same command again never loses finished rows."""
    if args.resume and args.overwrite:
        raise UsageError("--resume and --overwrite: choose one (go on from the earlier rows, or start again)")
    if args.overwrite or not results.exists():
        return []
    try:
        rows = json.loads(results.read_text(encoding="utf-8")).get("rows") or []
    except (OSError, ValueError, AttributeError) as e:
        if args.resume:
            raise UsageError(f"--resume: {results} cannot be read ({e}); pass --overwrite to start again") from None
        raise UsageError(f"--out: {results} exists and cannot be read; pass --overwrite to replace it") from None
    if rows and not args.resume:
        n = len(rows)
        raise UsageError(f"--out: {results} holds {n} row{'s' * (n != 1)} of an earlier run; pass --resume to go "
                         f"on from them, or --overwrite to start again")
    return list(rows)


def cmd_bench_grids(args) -> int:
    """The sampled kinds' costs (eval/grid_costs.py): the page and its results.json beside it."""
    import importlib.util

    from .eval import grid_costs
    out = Path(args.out)
    if out.suffix != ".md":
        raise UsageError(f"--out {out}: --grids writes a page: give a .md file (docs/grid_costs.md)")
    if not (out.parent if str(out.parent) else Path(".")).is_dir():
        raise UsageError(f"--out {out}: the folder {out.parent} does not exist")
    node = None
    if importlib.util.find_spec("bpy") is not None:      # Blender's own node, timed beside the builders
        from .blender.grid_node import mesh_to_sdf_node_ms as node
    grid_costs.run(out, "python -m addon " + shlex.join(args.argv), node)
    return 0


def cmd_bench_scaling(args) -> int:
    """The scaling benchmark (eval/scaling.py): results.json, results.md, the plots, the README section."""
    # compile times are what a first frame costs: with Mesa's shader disk cache on, a program compiled
    # by an earlier run would load in no time (set before any GL context exists)
    os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "true")
    from .core.fileio import atomic_write_text
    from .eval import scaling
    out = Path(args.out)
    parent = out.parent if str(out.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"--out {out}: the folder {parent} does not exist")
    for page in args.readme or ():
        if not Path(page).is_file():
            raise UsageError(f"--readme {page}: no such file (give the README or a docs page with a scaling section)")
    layouts = args.layouts or list(scaling.LAYOUTS)
    for lay in layouts:
        if lay not in scaling.scaling_scenes.SCENES:
            raise UsageError(f"--layouts: unknown layout '{lay}' (choose from {', '.join(scaling.scaling_scenes.SCENES)})")
    counts = args.counts or list(scaling.COUNTS)
    if any(n < 1 or n > 100_000 for n in counts):
        raise UsageError("--counts: object counts must be 1 to 100000")
    size = args.size or scaling.scaling_scenes.SIZE
    out.mkdir(parents=True, exist_ok=True)
    results = out / "results.json"
    command = "python -m addon " + shlex.join(args.argv)
    earlier = _earlier_rows(args, results)
    same = (list(size), [None, None])
    done = [r for r in earlier if [r.get("width"), r.get("height")] in same and "study" not in r]
    others = [r for r in earlier if [r.get("width"), r.get("height")] not in same]   # kept as they are

    def save(rows):
        atomic_write_text(results, json.dumps({"command": command, "size": list(size), "rows": others + rows},
                                              indent=1) + "\n")
    rows = scaling.run(layouts, counts, size=size, rounds=args.repeats, done=done, on_rows=save,
                       log=lambda line: print(line, file=sys.stderr, flush=True))
    if args.threshold:
        study = scaling.threshold_study(size=size, log=lambda line: print(line, file=sys.stderr, flush=True))
        rows = rows + [dict(r, study="threshold") for r in study]
    else:                                    # an earlier run's study stays until a run makes a new one
        rows = rows + [r for r in earlier if "study" in r and [r.get("width"), r.get("height")] in same]
    save(rows)
    figures = scaling.plots([r for r in rows if "study" not in r], out)
    scaling.write_report(rows, out, figures, command, args.readme or ())
    return 0


def _bench_report(rows: list[dict], meta: dict, out: Path, figures: list, pages) -> None:
    """results.md, the time-against-error plots and the benchmark sections of the README and the docs
    pages, from the rows (of this run, or of an earlier one's results.json: `bench --tables-from`)."""
    from .core.fileio import atomic_write_text
    from .eval import bench_report
    from .eval.report import replace_sections
    report = bench_report.build(rows, meta, out, figures)
    atomic_write_text(out / "results.md", report.markdown)
    print(report.markdown)
    if pages:
        replace_sections(pages, report.sections)


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="python -m addon", description="Fast SDF Preview: render, compare, benchmark, stress.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("render", help="render a preset to EXR or PNG")
    r.add_argument("--preset", required=True,
                   help="preset name (presets/NAME.json), path to a preset file, or a .blend file (its active scene)")
    r.add_argument("--blend", help="also save the Blender scene built from the preset to this .blend file")
    r.add_argument("--size", type=_size, help="WIDTHxHEIGHT (default: the preset's resolution)")
    r.add_argument("--out", required=True, help="output image, .exr (R G B A Z steps) or .png")
    r.add_argument("--stats", help="write the frame's stats JSON here (with --frames: #### names the frame; "
                                   "by default each frame's stats go beside its image, frame_0001.json)")
    r.add_argument("--frames", metavar="START-END[:STEP]",
                   help="render a frame range, one file per frame: --out names the frame with #### "
                        "(out/frame_####.exr); frames whose image exists are skipped")
    r.add_argument("--overwrite", nargs="?", const=True, default=False, type=_yes_no, metavar="true|false",
                   help="with --frames: render frames whose image exists again (a farm template may pass "
                        "--overwrite=false)")
    r.add_argument("--no-blender", action="store_true", help="build the scene model directly, without bpy")
    r.add_argument("--enable-autoexec", nargs="?", const=True, default=False, type=_yes_no, metavar="true|false",
                   help="trust a .blend's Python (drivers' expressions run unrestricted), as Blender's -y does; "
                        "without it a driver that needs it is an error")
    r.add_argument("--converged", action="store_true",
                   help="the converged image every error is measured against (sphere, 16 spp, hit threshold 0.01 "
                        "of the footprint, 4096 steps), whatever --method and --spp say")
    _add_trace_options(r)
    r.set_defaults(func=cmd_render)

    c = sub.add_parser("compare", help="PSNR, SSIM, FLIP and missed-surface pixels of TEST against REF")
    c.add_argument("ref")
    c.add_argument("test")
    c.add_argument("--json", action="store_true", help="print the metrics as JSON")
    c.add_argument("--converged", metavar="FILE",
                   help="also measure REF and TEST against this converged image (render --converged) and give "
                        "the error TEST adds over REF")
    c.set_defaults(func=cmd_compare)

    me = sub.add_parser("mesh", help="bake the field to a coloured mesh (.ply, .obj) or an OpenVDB level set (.vdb)")
    me.add_argument("--preset", required=True, help="preset name (presets/NAME.json) or path to a preset file")
    me.add_argument("--resolution", type=int, default=256, help="voxels across the scene's largest side "
                    "(default 256); a scene with a plane or an endless repetition is baked inside the box "
                    "around its bounded parts")
    me.add_argument("--out", required=True, help="output file: .ply or .obj (vertex colours) or .vdb")
    me.add_argument("--blender", action="store_true",
                    help="load the preset through headless Blender (empties, then extraction), as render does")
    me.set_defaults(func=cmd_mesh)

    pv = sub.add_parser("preview", help="the add-on's preview image, made by its operators in headless Blender")
    pv.add_argument("--preset", required=True)
    pv.add_argument("--size", type=_size)
    pv.add_argument("--method", default=DEFAULT_METHOD, choices=methods.offered())
    pv.add_argument("--out", required=True, help="a .png file")
    pv.set_defaults(func=cmd_preview)

    d = sub.add_parser("demo", help="what `make demo` runs")
    d.add_argument("--preset", default="primitives")
    d.add_argument("--size", type=_size)
    d.add_argument("--out-dir", default="out")
    d.add_argument("--method", default=DEFAULT_METHOD)
    d.set_defaults(func=cmd_demo, spp=None, shadows=None)
    b = sub.add_parser("bench", help="run time against error for every method, side by side")
    b.add_argument("--scenes", nargs="+", default=["primitives", "columns", "temple", "sponza"])
    b.add_argument("--methods", nargs="+", default=["sphere", "skipping"],
                   help="methods, each optionally with setting overrides: skipping:head_start=paper,lowres_factor=8")
    b.add_argument("--size", type=_size, default=None, help="frame size (default 960x540; --scaling: 480x270)")
    b.add_argument("--spp", type=int, nargs="+", choices=(1, 4, 16), default=[1])
    b.add_argument("--shadows", nargs="+", choices=("off", "on"), default=["off", "on"])
    b.add_argument("--repeats", type=int, default=3, help="timed runs per frame (the median is reported)")
    b.add_argument("--warmup", type=int, default=1,
                   help="untimed full-size runs before the timed ones (the programs compile before, on a small frame)")
    b.add_argument("--ablation", action="store_true",
                   help="add the paper's ablation: its method with both parts (ET & SC), without scaling "
                        "(W/O SC), without early termination (W/O ET)")
    b.add_argument("--sweeps", action="store_true",
                   help="add parameter sweeps: skipping's scale factor, epsilon and low-res factor, enhanced's "
                        "omega, relaxed's b (at the first spp and shadow setting)")
    b.add_argument("--readme", nargs="+", metavar="PAGE",
                   help="rewrite the benchmark sections these Markdown files hold (the README's headline table, "
                        "the long tables of docs/benchmark.md)")
    b.add_argument("--out", required=True, help="output folder: results.json, results.md")
    b.add_argument("--converged-cache", metavar="DIR",
                   help="where the converged images are kept between runs (default: OUT/converged)")
    b.add_argument("--no-converged", action="store_true",
                   help="measure against same-spp sphere only, not against the converged image")
    b.add_argument("--overwrite", action="store_true",
                   help="start again: replace the rows an earlier run left in OUT/results.json (without "
                        "--resume or --overwrite, a results file with rows is refused)")
    b.add_argument("--resume", action="store_true",
                   help="keep the rows of an interrupted run's results.json in --out and render only the rest "
                        "(their frame times then come from two processes)")
    b.add_argument("--tables-from", metavar="RESULTS_JSON", nargs="+",
                   help="render nothing: rebuild results.md, the plots and the README sections from earlier "
                        "runs' results.json (several merge)")
    b.add_argument("--scaling", action="store_true",
                   help="the scaling benchmark instead: frame time, a GPU's cost, compile time and the first image "
                        "after a move and after adding an object against the object count, with and without region "
                        "lists (default size 480x270; docs/scaling.md)")
    b.add_argument("--layouts", nargs="+", metavar="LAYOUT", help="--scaling: grid, random, smooth (default grid random)")
    b.add_argument("--counts", nargs="+", type=int, metavar="N", help="--scaling: object counts (default 25 100 400 1600 6400)")
    b.add_argument("--threshold", action="store_true",
                   help="--scaling: also the small scenes that decide where an instanced program starts to pay")
    b.add_argument("--grids", action="store_true",
                   help="the sampled kinds' costs instead: a mesh grid's build time (OpenVDB, numpy, Blender's own "
                        "node where bpy has it) and memory per resolution, and a mesh frame against the analytic "
                        "sphere's; --out is the page to write (docs/grid_costs.md)")
    b.set_defaults(func=cmd_bench, command_line=None)

    pr = sub.add_parser("profile", help="where a frame's time goes: the full pass with parts left out, side by side")
    pr.add_argument("--preset", required=True, help="preset name or path")
    pr.add_argument("--size", type=_size, default=(960, 540))
    pr.add_argument("--rounds", type=int, default=5, help="interleaved timed rounds (the fastest run is kept)")
    pr.add_argument("--out", help="also write the table to this .md file")
    _add_trace_options(pr)
    pr.set_defaults(func=cmd_profile, no_blender=True, blend=None)

    mi = sub.add_parser("micro", help="microbenchmarks of the GL driver: branches, loops, uniform reads")
    mi.add_argument("--size", type=_size, default=(960, 540))
    mi.add_argument("--runs", type=int, default=4, help="timed runs per case (the fastest is kept)")
    mi.add_argument("--out", help="also write the table to this .md file")
    mi.set_defaults(func=cmd_micro)

    la = sub.add_parser("latency", help="the live preview's edit latency and CPU time per edit (headless Blender)")
    la.add_argument("--scenes", nargs="+", default=["primitives", "columns", "temple", "sponza", "grid1200"],
                    help="presets, and grid1200 (1,200 primitives)")
    la.add_argument("--size", type=_size, default=(960, 540))
    la.add_argument("--grid-size", type=_size, default=(240, 135),
                    help="frame size of grid1200 (its CPU time per edit does not depend on it)")
    la.add_argument("--spp", type=int, choices=(1, 4, 16), default=4, help="the panel's samples (full quality)")
    la.add_argument("--edits", type=int, default=10, help="edits per scene (the median is reported)")
    la.add_argument("--out", default="docs/latency")
    la.add_argument("--readme", nargs="+", metavar="PAGE",
                    help="rewrite the latency sections these Markdown files hold (the README's summary line, "
                         "the table in docs/benchmark.md)")
    la.set_defaults(func=cmd_latency)

    from .eval import stress
    stress.add_parser(sub)

    g = sub.add_parser("gallery", help="ground-truth pictures of the paper's scenes and their cost table")
    g.add_argument("--scenes", nargs="+", default=["primitives", "columns", "temple", "sponza"])
    g.add_argument("--size", type=_size, default=(960, 540))
    g.add_argument("--out", default="docs/images")
    g.add_argument("--readme", help="rewrite this README's gallery section with the table")
    g.add_argument("--no-blender", action="store_true", help="skip the check through headless Blender")
    g.set_defaults(func=cmd_gallery)
    return ap


class Terminated(BaseException):
    """SIGTERM (a farm's cancel, `kill`): unwinds like Ctrl+C so that every `finally` runs and no
    temporary or frame claim is left behind."""


def _on_sigterm(signum, frame):
    raise Terminated()


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    args.argv = [str(a) for a in (sys.argv[1:] if argv is None else argv)]
    import signal
    import threading
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    else:
        previous = None
    try:
        return args.func(args)
    except Terminated:
        sys.stderr.write("terminated\n")
        return 143
    except SDFError as e:
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        if isinstance(e, SceneError) and getattr(args, "preset", None):
            msg = f"{args.preset}: {msg}"            # which scene's object
        sys.stderr.write(f"error: {msg}\n")
        return EXIT_USAGE
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _unregister_blender() -> None:
    """A clean end of the process where a command went through Blender (blender.shutdown)."""
    blender = sys.modules.get(f"{__package__}.blender")
    if blender is not None:
        blender.shutdown()


if __name__ == "__main__":
    try:
        code = main()
    finally:
        _unregister_blender()
    sys.exit(code)
