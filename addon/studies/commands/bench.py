"""python -m addon bench: time against error for every method (and --scaling, --grids, --tables-from)."""
from __future__ import annotations

import json
import os
import shlex
import sys
from pathlib import Path

from ...commands.common import UsageError, check_pages, frame_size, out_folder
from ...core.preset import PAPER_SCENES
from ...core.scene import SPP_CHOICES
from ...gpu import methods


def add_parser(sub):
    # one add_argument per flag, as the contract (DESIGN.md) lists them: alike in shape, each its own flag
    b = sub.add_parser("bench", help="run time against error for every method, side by side")
    b.add_argument("--scenes", nargs="+", default=list(PAPER_SCENES))
    b.add_argument("--methods", nargs="+", default=[methods.GROUND_TRUTH, methods.DEFAULT],
                   help="methods, each optionally with setting overrides: skipping:head_start=paper,lowres_factor=8")
    b.add_argument("--size", type=frame_size, default=None, help="frame size (default 960x540; --scaling: 480x270)")
    b.add_argument("--spp", type=int, nargs="+", choices=SPP_CHOICES, default=[1])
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
    return b


def run(args) -> int:
    if args.scaling:
        return _scaling(args)
    if args.grids:
        return _grids(args)
    args.size = args.size or (960, 540)
    from .. import bench
    out = out_folder(args.out)
    check_pages(args.readme, "bench sections")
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
    from ...core import preset
    configs = [bench.parse_config(m) for m in args.methods]
    if args.ablation:
        configs += bench.ablation_configs()
    if args.sweeps:
        configs += bench.sweep_configs()
    for name in args.scenes:          # a bad scene is one line now, not after an hour of rendering
        preset.load(name)
    shadow_modes = tuple({"off": False, "on": True}[s] for s in args.shadows)
    out.mkdir(parents=True, exist_ok=True)
    command = "python -m addon " + shlex.join(args.argv)
    meta = {"command": command, "size": list(args.size), "repeats": args.repeats, "warmup": args.warmup,
            "spp": list(args.spp), "shadows": list(shadow_modes), "compile_run": "full size",
            "rounds": True, "statistic": "fastest"}
    done, others = _by_size(_earlier_rows(args, out / "results.json"), args.size)
    if done:
        meta["resumed"] = True
    progress = bench.Progress(bench.count_frames(configs, args.scenes, args.spp, shadow_modes) - len(done))
    figures = bench.FigureCollector(args.spp[0], shadow_modes[0], store=out / "figure-data", size=args.size)
    # every new row is written at once: an interrupted run keeps what it measured (and --resume goes on)
    from ...eval.converged import ConvergedCache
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


def _by_size(rows: list[dict], size) -> tuple[list[dict], list[dict]]:
    """An earlier run's rows at this frame size (and those without one), and the others, which a
    run keeps as they are."""
    same = [list(size), [None, None]]
    return ([r for r in rows if [r.get("width"), r.get("height")] in same],
            [r for r in rows if [r.get("width"), r.get("height")] not in same])


def _grids(args) -> int:
    """The sampled kinds' costs (studies/grid_costs.py): the page and its results.json beside it."""
    import importlib.util

    from .. import grid_costs
    if Path(args.out).suffix != ".md":
        raise UsageError(f"--out {args.out}: --grids writes a page: give a .md file (docs/grid_costs.md)")
    out = out_folder(args.out)
    node = None
    if importlib.util.find_spec("bpy") is not None:      # Blender's own node, timed beside the builders
        from ...blender.studies.grid_node import mesh_to_sdf_node_ms as node
    grid_costs.run(out, "python -m addon " + shlex.join(args.argv), node)
    return 0


def _scaling(args) -> int:
    """The scaling benchmark (studies/scaling.py): results.json, results.md, the plots, the README section."""
    # compile times are what a first frame costs: with Mesa's shader disk cache on, a program compiled
    # by an earlier run would load in no time (set before any GL context exists)
    os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "true")
    from ...core.fileio import atomic_write_text
    from .. import scaling
    out = out_folder(args.out)
    check_pages(args.readme, "a scaling section")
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
    same, others = _by_size(_earlier_rows(args, results), size)
    done = [r for r in same if "study" not in r]

    def save(rows):
        atomic_write_text(results, json.dumps({"command": command, "size": list(size), "rows": others + rows},
                                              indent=1) + "\n")
    rows = scaling.run(layouts, counts, size=size, rounds=args.repeats, done=done, on_rows=save,
                       log=lambda line: print(line, file=sys.stderr, flush=True))
    if args.threshold:
        study = scaling.threshold_study(size=size, log=lambda line: print(line, file=sys.stderr, flush=True))
        rows = rows + [dict(r, study="threshold") for r in study]
    else:                                    # an earlier run's study stays until a run makes a new one
        rows = rows + [r for r in same if "study" in r]
    save(rows)
    figures = scaling.plots([r for r in rows if "study" not in r], out)
    scaling.write_report(rows, out, figures, command, args.readme or ())
    return 0


def _bench_report(rows: list[dict], meta: dict, out: Path, figures: list, pages) -> None:
    """results.md, the time-against-error plots and the benchmark sections of the README and the docs
    pages, from the rows (of this run, or of an earlier one's results.json: `bench --tables-from`)."""
    from ...core.fileio import atomic_write_text
    from .. import bench_report
    from ..report import replace_sections
    report = bench_report.build(rows, meta, out, figures)
    atomic_write_text(out / "results.md", report.markdown)
    print(report.markdown)
    if pages:
        replace_sections(pages, report.sections)
