"""Bake benchmark: time, peak memory and the share spent evaluating the field, per paper scene and
resolution. Each bake runs in its own process, so its peak resident memory is its own.

    python -m addon bake-bench --out docs/bake.md [--scenes ...] [--resolutions 256 512]
"""
from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def one(scene_name: str, resolution: int, fmt: str) -> dict:
    """In this process: bake and write, return the stats with peak memory."""
    from ..core import preset
    from ..gpu.renderer import Renderer
    from ..gpu.sampling import bake_to_file
    scene = preset.load(scene_name)
    r = Renderer()
    t = time.perf_counter()
    import numpy as np
    warm = np.random.default_rng(0).uniform(-1, 1, (4096, 3))
    r.evaluate(scene, warm)                 # compile first (both variants): the bake's time is the bake's
    r.evaluate(scene, warm, "mapMat")
    compile_s = time.perf_counter() - t
    with tempfile.TemporaryDirectory() as d:
        bake = bake_to_file(scene, resolution, Path(d) / f"bake{fmt}", r)
        size = (Path(d) / f"bake{fmt}").stat().st_size
    st = dict(bake.stats, scene=scene_name, format=fmt, compile_s=compile_s, file_bytes=size,
              peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, device=r.device)
    return st


def table(rows: list[dict]) -> str:
    out = ["| scene | voxels across | output | total s | field s (share) | field evaluations | bricks sampled "
           "| vertices / active voxels | peak memory MB |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            out.append(f"| {r['scene']} | {r['resolution']} | {r['format']} | {r['error']} | | | | | |")
            continue
        what = r.get("vertices", r.get("active_voxels"))
        out.append(f"| {r['scene']} | {r['resolution']} | {r['format']} | {r['total_s'] + r.get('write_s', 0):.1f} | "
                   f"{r['field_s']:.1f} ({100 * r['field_s'] / max(r['total_s'], 1e-9):.0f} %) | "
                   f"{r['evaluations']:,} | {r['bricks']:,} of {r.get('bricks_total', 0):,} | {what:,} | "
                   f"{r['peak_rss_mb']:.0f} |")
    return "\n".join(out)


#: what the page says it measures (its table follows)
PAGE_INTRO = " ".join("""
Each bake runs in its own process; the program is compiled before the clock starts. *total* is sampling the
narrow band coarse to fine, marching cubes, projection, sharpening, colours and writing; *field* is the part
spent evaluating the generated map()/mapMat() on the GPU (here llvmpipe, on the CPU). Peak memory is the
process's peak resident set. Scenes with a ground plane are baked inside the box around their bounded parts plus
2.5 % (the plane becomes a slab).
""".split())


#: a bake's own process: it imports what the bake needs and no more (not the command line's registry),
#: so that its peak memory is the bake's
_ONE = ("import json, sys; from addon.studies.bake_bench import one; "
        "print(json.dumps(one(sys.argv[1], int(sys.argv[2]), sys.argv[3])))")


def measure(scenes, resolutions, formats, timeout: float, progress=lambda row: None) -> list[dict]:
    """Every bake, each in its own process (`one`): its stats, or the line it failed with, or that
    it took longer than `timeout` seconds."""
    rows = []
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    for res in resolutions:
        for fmt in formats:
            for name in scenes:
                try:
                    p = subprocess.run([sys.executable, "-c", _ONE, name, str(res), fmt],
                                       capture_output=True, text=True, env=env, timeout=timeout)
                    row = json.loads(p.stdout.strip().splitlines()[-1]) if p.returncode == 0 else \
                        {"scene": name, "resolution": res, "format": fmt, "error": p.stderr.strip().splitlines()[-1]}
                except subprocess.TimeoutExpired:
                    row = {"scene": name, "resolution": res, "format": fmt, "error": f"over {timeout:.0f} s"}
                rows.append(row)
                progress(row)
    return rows
