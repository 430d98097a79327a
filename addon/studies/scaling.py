"""The scaling benchmark (`python -m addon bench --scaling`): what a frame and an edit cost against
the number of objects, with and without region lists.

For each layout of studies/scaling_scenes.py and object count, three programs side by side, each in a
renderer of its own (so that its first frame compiles, with Mesa's shader disk cache off):

- `lists`: the instanced program (code per shape, objects as data) with its tile and cell lists;
- `no lists`: the same program with every member evaluated everywhere;
- `written`: the written program (every node in the code: what the renderer did before instancing).

Per method (`sphere`, the ground truth, and `skipping`, shipped): the warm frame (the fastest of
the rounds, every program and method in turn), the first frame's cost over a warm one (the program's
compile and the driver's build at its first draw), steps and evaluations per pixel, what a GPU's
warps pay (studies/gpu_model.py), the first image after moving one object and after adding one of a
shape the scene has, the lists' build, and the error against the same scene's frame without lists.
A row whose program stopped loops at the iteration budget (llvmpipe's loop cap) is marked invalid:
its image is not the method's. Programs too slow to measure at a size (a first frame or a warm
frame over the budget at the size before) are left out with the reason.
"""
from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import SDFError
from ..eval import metrics
from ..gpu.settings import TraceSettings, method_defaults
from . import gpu_model, scaling_scenes

COUNTS = (25, 100, 400, 1600, 6400)
LAYOUTS = ("grid", "random")
METHODS = ("sphere", "skipping")
PROGRAMS = {"lists": {"layout": "instanced", "lists": "both"},
            "no lists": {"layout": "instanced", "lists": "none"},
            "written": {"layout": "written"}}
# a program is left out at the next size once a frame of it took this long (seconds)
FIRST_FRAME_BUDGET_S = 300.0
WARM_FRAME_BUDGET_S = 60.0


@dataclass
class Budget:
    first_s: float = FIRST_FRAME_BUDGET_S
    warm_s: float = WARM_FRAME_BUDGET_S


def settings_for(program: str, method: str) -> TraceSettings:
    return method_defaults(method).with_(**PROGRAMS[program])


def _wall(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, (time.perf_counter() - t0) * 1e3


def measure(layout: str, n: int, programs=tuple(PROGRAMS), methods=METHODS, size=scaling_scenes.SIZE,
            rounds: int = 3, skip: dict | None = None, log=None) -> list[dict]:
    """Rows for one scene: every program and method (those in `skip`, program -> reason, left out)."""
    from ..gpu.renderer import Renderer, program_compiles
    skip = skip or {}
    scene = scaling_scenes.scene(layout, n)
    moved = scaling_scenes.moved(scene, layout)
    grown = scaling_scenes.with_one_more(scene, layout)
    rows: list[dict] = []
    live = {}
    for prog in programs:
        if prog in skip:
            for m in methods:
                rows.append({"layout": layout, "n": n, "program": prog, "method": m, "measured": False,
                             "reason": skip[prog]})
            continue
        r = Renderer()
        entry = {"renderer": r, "first": {}, "frames": {}, "times": {m: [] for m in methods}}
        for m in methods:
            c0 = program_compiles()
            f, ms = _wall(lambda: r.render(scene, settings_for(prog, m), size=size))
            entry["first"][m] = (ms, f.stats.compile_ms, program_compiles() - c0)
            if log:
                log(f"{layout} {n} {prog} {m}: first frame {ms / 1e3:.1f} s")
        live[prog] = entry
    for _ in range(rounds):          # warm frames in rounds: every program and method in turn
        for prog, entry in live.items():
            for m in methods:
                f = entry["renderer"].render(scene, settings_for(prog, m), size=size)
                entry["times"][m].append(f.stats.frame_ms)
                entry["frames"][m] = f
    for prog, entry in live.items():
        r = entry["renderer"]
        for m in methods:
            s = settings_for(prog, m)
            f = entry["frames"][m]
            counted = r.render(scene, s.with_(count_primitives=True), size=size)
            model = gpu_model.frame_model(counted)
            _, move_ms = _wall(lambda: r.render(moved, s, size=size))
            move_stats = r.last_prepared
            r.render(scene, s, size=size)
            c0 = program_compiles()
            _, add_ms = _wall(lambda: r.render(grown, s, size=size))
            add_compiles = program_compiles() - c0
            r.render(scene, s, size=size)
            warm = min(entry["times"][m])
            first_ms, compile_ms, compiles = entry["first"][m]
            st = f.stats
            px = f.width * f.height
            rows.append({
                "layout": layout, "n": n, "nodes": st.node_count, "program": prog, "method": m, "measured": True,
                "width": f.width, "height": f.height, "frame_ms": warm, "frame_ms_runs": entry["times"][m],
                "first_frame_ms": first_ms, "first_over_warm_ms": first_ms - warm, "compile_ms": compile_ms,
                "compiles": compiles, "steps_per_pixel": st.steps_per_pixel,
                "evaluations_per_pixel": model["evaluations"]["mean"],
                "gpu_warp_evaluations_per_pixel": model["evaluations"]["warp_8x4"],
                "gpu_warp_steps_per_pixel": model["steps"]["warp_8x4"],
                "llvmpipe_group_evaluations_per_pixel": model["evaluations"]["llvmpipe_4x2"],
                "gpu_model": model,
                "move_ms": move_ms, "move_prepare_ms": move_stats.ms if move_stats else None,
                "add_ms": add_ms, "add_compiles": add_compiles,
                "capped_pixels": st.capped_pixels + st.capped_texels, "step_limit_samples": st.step_limit_samples,
                "valid": st.capped_pixels + st.capped_texels == 0, "shapes": st.shapes, "lists": st.lists,
                "device": st.device, "nan_pixels": st.nan_pixels,
                "ms_per_million_evaluations": warm / (model["evaluations"]["mean"] * px / 1e6)
                if model["evaluations"]["mean"] > 0 else None})
            if log:
                log(f"{layout} {n} {prog} {m}: warm {warm:.0f} ms, first over warm {(first_ms - warm) / 1e3:.1f} s, "
                    f"move {move_ms:.0f} ms, add {add_ms:.0f} ms ({add_compiles} compiles), "
                    f"warp evaluations {model['evaluations']['warp_8x4']:.1f}/px")
    # errors: every program's frame against the same method's frame without lists (and the written one)
    for row in rows:
        if not row.get("measured"):
            continue
        f = live[row["program"]]["frames"][row["method"]]
        for ref_prog in ("no lists", "written"):
            if ref_prog == row["program"] or ref_prog not in live:
                continue
            ref = live[ref_prog]["frames"][row["method"]]
            key = ref_prog.replace(" ", "_")
            if ref.stats.capped_pixels or ref.stats.capped_texels:
                row[f"vs_{key}"] = {"valid": False, "reason": "the reference stopped loops at the iteration budget"}
                continue
            m = metrics.compare_frames(ref, f)
            row[f"vs_{key}"] = {"valid": True, "psnr": None if math.isinf(m["psnr"]) else m["psnr"],
                                "missed_fraction": m["missed_fraction"], "flip": m["flip"]}
    for entry in live.values():
        entry["renderer"].release()
    return rows


def run(layouts=LAYOUTS, counts=COUNTS, programs=tuple(PROGRAMS), methods=METHODS, size=scaling_scenes.SIZE,
        rounds: int = 3, budget: Budget | None = None, done: list[dict] | None = None, on_rows=None,
        log=None) -> list[dict]:
    """Every layout and count; a program is left out at the next count of a layout once its frames
    went over the budget. `done` rows (an earlier run's) are kept and their scenes not measured again."""
    budget = budget or Budget()
    rows = list(done or [])
    for layout in layouts:
        skip: dict[str, str] = {}
        for n in counts:
            prior = [r for r in rows if r["layout"] == layout and r["n"] == n]
            if prior:
                new = prior
            else:
                new = measure(layout, n, programs, methods, size, rounds, dict(skip), log)
                rows += new
                if on_rows:
                    on_rows(rows)
            for r in new:
                if not r.get("measured"):
                    if r["program"] not in skip and "reason" in r:
                        skip[r["program"]] = r["reason"]
                    continue
                if r["first_frame_ms"] > budget.first_s * 1e3:
                    skip[r["program"]] = f"its first frame took {r['first_frame_ms'] / 1e3:.0f} s at {n} objects"
                elif r["frame_ms"] > budget.warm_s * 1e3:
                    skip[r["program"]] = f"a warm frame took {r['frame_ms'] / 1e3:.0f} s at {n} objects"
    return rows


def threshold_study(counts=(9, 16, 25, 36, 49, 64, 81, 100), layouts=("grid", "random", "smooth"),
                    size=scaling_scenes.SIZE, rounds: int = 3, log=None) -> list[dict]:
    """Where the written program stops paying: warm frames and first frames of `written` and `lists`
    (skipping) on small scenes, to choose TraceSettings.layout's auto threshold (INSTANCED_FROM)."""
    rows = []
    for layout in layouts:
        for n in counts:
            for r in measure(layout, n, ("lists", "written"), ("skipping",), size, rounds, log=log):
                rows.append({k: r[k] for k in ("layout", "n", "nodes", "program", "method", "frame_ms",
                                               "first_frame_ms", "move_ms", "add_ms", "add_compiles")})
    return rows


# ---- the report -----------------------------------------------------------------------------------

def _fmt_ms(v):
    if v is None:
        return "-"
    return f"{v / 1e3:.1f} s" if v >= 10_000 else f"{v:.0f} ms"


def _get(rows, **kw):
    for r in rows:
        if all(r.get(k) == v for k, v in kw.items()):
            return r
    return None


def tables(rows: list[dict]) -> str:
    """One table per layout: per count and method, the three programs' figures side by side."""
    from .report import markdown_table
    out = []
    for layout in sorted({r["layout"] for r in rows}, key=lambda v: (v not in LAYOUTS, v)):
        lr = [r for r in rows if r["layout"] == layout]
        head = ["objects", "method", "frame: lists / no lists / written", "GPU model, evaluations/px (warp 8x4)",
                "steps/px", "first frame over a warm one", "first image after a move", "after adding one",
                "lists vs no lists"]
        body = []
        for n in sorted({r["n"] for r in lr}):
            for m in METHODS:
                cells = {p: _get(lr, n=n, method=m, program=p) for p in PROGRAMS}
                if not any(cells.values()):
                    continue

                def col(key, fmt=_fmt_ms):
                    vals = []
                    for p in PROGRAMS:
                        c = cells[p]
                        if c is None or not c.get("measured"):
                            vals.append("-")
                        else:
                            v = fmt(c[key])
                            vals.append(v + ("*" if not c["valid"] else ""))
                    return " / ".join(vals)
                lists = cells["lists"] if cells["lists"] and cells["lists"].get("measured") else None
                vs = lists.get("vs_no_lists") if lists else None
                err = ("-" if vs is None else (f"{vs['psnr']:.1f} dB, {100 * vs['missed_fraction']:.2f} % missed"
                                               if vs["valid"] and vs["psnr"] is not None else
                                               ("identical" if vs["valid"] else "no valid reference")))
                adds = col("add_ms")
                comp = []
                for p in PROGRAMS:
                    c = cells[p]
                    comp.append("-" if not c or not c.get("measured") else ("compiles" if c["add_compiles"] else "no compile"))
                body.append([n, m, col("frame_ms"), col("gpu_warp_evaluations_per_pixel", lambda v: f"{v:.0f}"),
                             col("steps_per_pixel", lambda v: f"{v:.1f}"), col("first_over_warm_ms"),
                             col("move_ms"), f"{adds} ({' / '.join(comp)})", err])
        out.append(f"**{layout}** (`studies/scaling_scenes.py`), figures as lists / no lists / written:\n\n"
                   + markdown_table(head, body))
    notes = sorted({f"{r['layout']} {r['n']}: {r['program']} not measured: {r['reason']}" for r in rows
                    if not r.get("measured") and r.get("reason")})
    if notes:
        out.append("Left out: " + "; ".join(notes) + ".")
    if any(r.get("measured") and not r["valid"] for r in rows):
        out.append("\\* stopped loops at the iteration budget (llvmpipe's loop cap): not that method's image.")
    return "\n\n".join(out)


def plots(rows: list[dict], out: Path) -> list[Path]:
    """Each figure against the object count, log axes, one line per program and method."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figs = []
    measures = (("frame_ms", "warm frame (ms)"), ("gpu_warp_evaluations_per_pixel", "GPU model: evaluations / px"),
                ("first_over_warm_ms", "first frame over a warm one (ms)"), ("move_ms", "image after a move (ms)"),
                ("add_ms", "image after adding one object (ms)"))
    for layout in sorted({r["layout"] for r in rows if r["layout"] in LAYOUTS}):
        fig, axes = plt.subplots(1, len(measures), figsize=(4.2 * len(measures), 3.6))
        for ax, (key, label) in zip(axes, measures):
            for p, style in zip(PROGRAMS, ("-", "--", ":")):
                for m, colour in zip(METHODS, ("tab:blue", "tab:orange")):
                    pts = sorted((r["n"], r[key]) for r in rows if r["layout"] == layout and r["program"] == p
                                 and r["method"] == m and r.get("measured") and r.get(key) and r["valid"])
                    if pts:
                        ax.plot(*zip(*pts), style, color=colour, marker="o", ms=3, label=f"{m}, {p}")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel("objects")
            ax.set_title(label, fontsize=9)
            ax.grid(alpha=0.3, which="both")
        axes[0].legend(fontsize=7)
        fig.suptitle(f"{layout}: against the object count (llvmpipe)", fontsize=10)
        fig.tight_layout()
        path = out / f"scaling_{layout}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        figs.append(path)
    return figs


def targets(rows: list[dict]) -> str:
    """The issue's targets, each against the rows that decide it."""
    lines = []

    def frame(layout, n, prog="lists", m="skipping"):
        r = _get(rows, layout=layout, n=n, program=prog, method=m)
        return r["frame_ms"] if r and r.get("measured") and r["valid"] else None
    for layout in LAYOUTS:
        base = frame(layout, 25)
        for n, limit in ((1600, 3.0), (6400, 5.0)):
            v = frame(layout, n)
            if base and v:
                ok = v / base <= limit
                lines.append(f"- {layout}: skipping with lists at {n} objects is {v / base:.2f}x its frame at 25 "
                             f"(target: within {limit:.0f}x): {'met' if ok else 'not met'}.")
        firsts = [r["first_over_warm_ms"] for r in rows if r["layout"] == layout and r["program"] == "lists"
                  and r.get("measured") and r["method"] == "skipping"]
        if len(firsts) > 1:
            lines.append(f"- {layout}: the lists program's first frame costs {min(firsts) / 1e3:.1f} to "
                         f"{max(firsts) / 1e3:.1f} s over a warm one from 25 to {max(COUNTS)} objects "
                         f"(target: within 2x): {'met' if max(firsts) <= 2 * min(firsts) else 'not met'}.")
        for n in COUNTS:
            if n <= 100:
                continue
            a, b = frame(layout, n), frame(layout, n, "no lists")
            w = frame(layout, n, "written")
            without = min(v for v in (b, w) if v) if (b or w) else None
            if a and without:
                lines.append(f"- {layout} {n}: skipping with lists {without / a:.1f}x faster than without "
                             f"(target: 1.5x): {'met' if without / a >= 1.5 else 'not met'}.")
        r1 = _get(rows, layout=layout, n=1600, program="lists", method="skipping")
        r0 = _get(rows, layout=layout, n=1600, program="no lists", method="skipping")
        if r1 and r0 and r1.get("measured") and r0.get("measured"):
            ratio = r0["gpu_warp_evaluations_per_pixel"] / max(r1["gpu_warp_evaluations_per_pixel"], 1e-9)
            lines.append(f"- {layout} 1600: the GPU model's cost without lists is {ratio:.0f}x that with them "
                         f"(target: 5x): {'met' if ratio >= 5 else 'not met'}.")
        for n in COUNTS:
            s, k = frame(layout, n, m="sphere"), frame(layout, n)
            if s and k and k > s:
                lines.append(f"- {layout} {n}: skipping is slower than sphere ({s / k:.2f}x).")
    sm = [r for r in rows if r["layout"] == "smooth" and r.get("measured") and r["method"] == "skipping"]
    for r in sm:
        lines.append(f"- one smooth union of {r['n']} ({r['program']}): the first image after adding one object "
                     f"{r['add_ms'] / 1e3:.1f} s ({'a compile' if r['add_compiles'] else 'no compile'}; target: "
                     f"within 2 s, no compile).")
    return "\n".join(lines)


def threshold_table(rows: list[dict]) -> str:
    from .report import markdown_table
    head = ["layout", "objects", "nodes", "warm frame: written / instanced with lists",
            "first frame: written / instanced", "after adding one: written / instanced"]
    body = []
    for layout in sorted({r["layout"] for r in rows}):
        for n in sorted({r["n"] for r in rows if r["layout"] == layout}):
            w, i = (_get(rows, layout=layout, n=n, program=p) for p in ("written", "lists"))
            if not (w and i):
                continue
            body.append([layout, n, w["nodes"], f"{_fmt_ms(w['frame_ms'])} / {_fmt_ms(i['frame_ms'])}",
                         f"{_fmt_ms(w['first_frame_ms'])} / {_fmt_ms(i['first_frame_ms'])}",
                         f"{_fmt_ms(w['add_ms'])} / {_fmt_ms(i['add_ms'])}"])
    return markdown_table(head, body)


def summary(rows: list[dict]) -> str:
    """The README's table: skipping with and without lists, per layout and count."""
    from .report import markdown_table
    head = ["layout", "objects", "frame with lists", "without lists (best of the two)", "faster",
            "GPU model: warp evaluations/px, with / without", "first image after adding one: with / without"]
    body = []
    for layout in LAYOUTS:
        for n in COUNTS:
            a = _get(rows, layout=layout, n=n, program="lists", method="skipping")
            if not a or not a.get("measured"):
                continue
            others = [r for r in (_get(rows, layout=layout, n=n, program=p, method="skipping")
                                  for p in ("no lists", "written")) if r and r.get("measured")]
            best = min(others, key=lambda r: r["frame_ms"]) if others else None
            nl = _get(rows, layout=layout, n=n, program="no lists", method="skipping")
            wr = _get(rows, layout=layout, n=n, program="written", method="skipping")
            body.append([layout, n, _fmt_ms(a["frame_ms"]),
                         f"{_fmt_ms(best['frame_ms'])} ({best['program']})" if best else "not measured",
                         f"{best['frame_ms'] / a['frame_ms']:.1f}x" if best else "-",
                         f"{a['gpu_warp_evaluations_per_pixel']:.0f} / "
                         + (f"{nl['gpu_warp_evaluations_per_pixel']:.0f}" if nl and nl.get("measured") else "-"),
                         f"{_fmt_ms(a['add_ms'])} / " + (_fmt_ms(wr["add_ms"]) if wr and wr.get("measured") else "-")])
    return markdown_table(head, body)


def write_report(rows: list[dict], out: Path, figures, command: str, readmes) -> None:
    from ..core.fileio import atomic_write_text
    from .report import link, replace_sections
    main = [r for r in rows if "study" not in r]
    study = [r for r in rows if r.get("study") == "threshold"]
    device = next((r["device"] for r in main if r.get("device")), "")
    parts = [f"# Scaling\n\n`{command}` on {device}, {os.cpu_count()} cores; every time is the fastest of the "
             f"rounds of warm frames in one process, each program in a renderer of its own (Mesa's shader disk "
             f"cache off, so a first frame compiles).\n", tables(main)]
    parts += [f"![{p.stem}]({p.name})" for p in figures]
    parts.append("## The targets\n\n" + targets(main))
    if study:
        parts.append("## Where an instanced program starts to pay\n\nskipping, 480x270:\n\n" + threshold_table(study))
    atomic_write_text(out / "results.md", "\n\n".join(parts) + "\n")
    if readmes:
        replace_sections(readmes, {"scaling": lambda readme: (
            summary(main) + f"\n\nOn {device}; made by `{command}` ([every figure]({link(out / 'results.md', readme)})).")})
