"""Bake benchmark: time, peak memory and the share spent evaluating the field, per paper scene and
resolution. Each bake runs in its own process, so its peak resident memory is its own.

    python -m addon.studies.bake_bench --out docs/bake.md [--scenes ...] [--resolutions 256 512]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..core.preset import PAPER_SCENES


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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m addon.studies.bake_bench")
    ap.add_argument("--scenes", nargs="+", default=list(PAPER_SCENES))
    ap.add_argument("--resolutions", nargs="+", type=int, default=[256, 512])
    ap.add_argument("--formats", nargs="+", default=[".ply"], choices=[".ply", ".obj", ".vdb"])
    ap.add_argument("--out", help="write the page here (.md)")
    ap.add_argument("--readme", nargs="+", default=[], help="also rewrite the bake section of these pages")
    ap.add_argument("--timeout", type=float, default=900, help="seconds per bake before it is given up")
    ap.add_argument("--one", nargs=3, metavar=("SCENE", "RES", "FMT"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(one(args.one[0], int(args.one[1]), args.one[2])))
        return 0
    rows = []
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    for res in args.resolutions:
        for fmt in args.formats:
            for name in args.scenes:
                try:
                    p = subprocess.run([sys.executable, "-m", "addon.studies.bake_bench", "--one", name, str(res), fmt],
                                       capture_output=True, text=True, env=env, timeout=args.timeout)
                    row = json.loads(p.stdout.strip().splitlines()[-1]) if p.returncode == 0 else \
                        {"scene": name, "resolution": res, "format": fmt, "error": p.stderr.strip().splitlines()[-1]}
                except subprocess.TimeoutExpired:
                    row = {"scene": name, "resolution": res, "format": fmt, "error": f"over {args.timeout:.0f} s"}
                rows.append(row)
                print(table([row]).splitlines()[-1], flush=True)
    text = table(rows)
    device = next((r["device"] for r in rows if "device" in r), "")
    command = f"python -m addon.studies.bake_bench {' '.join(argv or sys.argv[1:])}"
    from .page import publish_page
    return publish_page("Baking the paper scenes", PAGE_INTRO, text, "bake", args.out, args.readme, device, command)


if __name__ == "__main__":
    sys.exit(main())
