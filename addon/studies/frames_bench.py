"""Frame-range benchmark: what a farm task pays besides its frames, and so how large its chunks
should be. The animated fixture's frames are rendered as a farm renders them: one process per
chunk running the headless command (`python -m addon render --frames CHUNK`, what the Open
Job Description template runs), for several chunk sizes. Each task's wall time is split into
its start-up (starting Python, importing bpy, building the preset in Blender, the GL context:
everything before the range's loop, which the command reports), and per frame the frame itself
(upload to read-back, from each frame's stats: on llvmpipe the first frame also builds the
shader variants) and the rest of the loop (posing the scene at the frame, compiling the
programs in a task's first frame, reading back, writing the EXR and the stats).

    python -m addon frames-bench --out docs/frames.md --readme README.md [--size 960x540]
"""
from __future__ import annotations

import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "tests" / "fixtures" / "animation" / "moving_ball.json"


def run_task(chunk: str, size: str, method: str, out: Path, blender: bool) -> dict:
    """One farm task in its own process: wall time, and the frames' stats."""
    cmd = [sys.executable, "-m", "addon", "render", "--preset", str(SCENE), "--frames", chunk, "--size", size,
           "--method", method, "--out", str(out / "frame_####.exr")] + ([] if blender else ["--no-blender"])
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {p.stderr.strip().splitlines()[-1]}")
    from ..core.frame_range import parse_frames
    stats = [json.loads((out / f"frame_{f:04d}.json").read_text()) for f in parse_frames(chunk)]
    loop = re.search(r"rendered \d+ frames? .* in ([0-9.]+) s", p.stdout)
    if loop is None:
        raise SystemExit(f"{' '.join(cmd)}: no summary line in its output")
    return {"wall_s": wall, "loop_s": float(loop.group(1)), "frames": len(stats),
            "frame_s": sum(s["frame_ms"] for s in stats) / 1e3, "device": stats[0]["device"]}


def measure(frames: int, chunks: list[int], size: str, method: str, blender_rows=(True,)) -> list[dict]:
    rows = []
    for blender in blender_rows:
        for chunk in chunks:
            with tempfile.TemporaryDirectory() as d:
                tasks = []
                for start in range(1, frames + 1, chunk):
                    end = min(frames, start + chunk - 1)
                    tasks.append(run_task(f"{start}-{end}", size, method, Path(d), blender))
            wall = sum(t["wall_s"] for t in tasks)
            frame_s = sum(t["frame_s"] for t in tasks)
            loop_s = sum(t["loop_s"] for t in tasks)
            rows.append({"path": "Blender" if blender else "--no-blender", "chunk": chunk, "tasks": len(tasks),
                         "frames": frames, "wall_s": wall, "per_frame_s": wall / frames, "frame_s": frame_s,
                         "startup_s": statistics.median(t["wall_s"] - t["loop_s"] for t in tasks),
                         "frame_ms": 1e3 * frame_s / frames, "rest_ms": 1e3 * (loop_s - frame_s) / frames,
                         "device": tasks[0]["device"]})
            print(table([rows[-1]]).splitlines()[-1], flush=True)
    return rows


def table(rows: list[dict]) -> str:
    out = ["| scene built | frames per task | tasks | total s | s per frame | start-up s per task (median) "
           "| frame ms (upload to read-back) | rest of the loop ms per frame | share in the frames |",
           "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['path']} | {r['chunk']} | {r['tasks']} | {r['wall_s']:.1f} | {r['per_frame_s']:.2f} | "
                   f"{r['startup_s']:.2f} | {r['frame_ms']:.0f} | {r['rest_ms']:.0f} | "
                   f"{100 * r['frame_s'] / r['wall_s']:.0f} % |")
    return "\n".join(out)


def page_intro(args) -> str:
    """What the page says it measures (its table follows)."""
    return (
        f"The {args.frames} frames of tests/fixtures/animation/moving_ball.json at {args.size} with "
        f"`{args.method}`, rendered as a farm renders them: one process per task, each running `python -m "
        "addon render --frames CHUNK` (the Open Job Description template's command). *Start-up* is a "
        "task's wall time before its range's loop: starting Python, importing bpy, building the preset in "
        "Blender (or reading it, `--no-blender`), the GL context. Per frame, *frame ms* is the stats' "
        "frame_ms (upload to read-back; on llvmpipe a task's first frame also builds the shader variants) "
        "and *rest of the loop* everything else in the loop: posing the scene at the frame, compiling the "
        "programs (a task's first frame), reading back, the stats and writing the zip-compressed float EXR "
        "(about 100 ms of it at 960x540 on this machine). *Share in the frames* is the frames' frame_ms "
        "over the tasks' wall time. The templates' default chunk is 10 frames: the start-up is then a "
        "third of a task here, less where frames take longer.")
