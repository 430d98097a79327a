"""The farm files do the real thing: `openjd run` of farm/openjd/sdf_render.template.yaml renders
a 6-frame range in chunks of 2 through the headless command, and the commands the Flamenco job
type issues, run in Blender (the bpy module) on the .blend, render the frames; each frame is, bit
for bit, a direct `render` of the same frame."""
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from addon.core.imagefile import read_image
from tests.helpers import run_main

ROOT = Path(__file__).resolve().parents[2]
TEMPLATE = ROOT / "farm" / "openjd" / "sdf_render.template.yaml"
ANIMATED = ROOT / "tests" / "fixtures" / "animation" / "moving_ball.json"
OPENJD = shutil.which("openjd", path=str(Path(sys.executable).parent)) or shutil.which("openjd")
needs_openjd = pytest.mark.skipif(OPENJD is None, reason="openjd-cli is not installed (make venv installs it)")


def _same(a: Path, b: Path):
    ia, ib = read_image(a), read_image(b)
    assert set(ia) == set(ib) == {"rgb", "alpha", "Z", "steps"}
    for ch in ia:
        assert np.array_equal(ia[ch], ib[ch]), f"{a.name} and {b.name} differ in {ch}"


def _direct(scene, frame: int, folder: Path) -> Path:
    code, _, err = run_main("render", "--preset", scene, "--frames", str(frame), "--out", folder / "direct_####.exr")
    assert code == 0, err
    return folder / f"direct_{frame:04d}.exr"


@needs_openjd
def test_openjd_accepts_the_template():
    r = subprocess.run([OPENJD, "check", str(TEMPLATE)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and "passes validation" in r.stdout, r.stdout + r.stderr


@needs_openjd
def test_openjd_run_renders_six_frames_in_chunks_of_two_as_direct_renders_do(bpy_mod, tmp_path):
    out = tmp_path / "farm"
    r = subprocess.run([OPENJD, "run", str(TEMPLATE), "-p", f"Scene={ANIMATED}", "-p", "Frames=1-6",
                        "-p", "ChunkSize=2", "-p", f"OutputDir={out}", "-p", f"Python={sys.executable}",
                        "-p", f"AddonPath={ROOT}"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert re.search(r"Chunks run: 3\b", r.stdout), r.stdout[-2000:]
    for lo, hi in ((1, 2), (3, 4), (5, 6)):        # each task rendered its own chunk
        assert re.search(rf"rendered 2 frames \({lo}-{hi}\)", r.stdout), r.stdout[-2000:]
    assert sorted(p.name for p in out.glob("*.exr")) == [f"frame_{f:04d}.exr" for f in range(1, 7)]
    for f in range(1, 7):
        assert json.loads((out / f"frame_{f:04d}.json").read_text())["frame"] == f
        _same(out / f"frame_{f:04d}.exr", _direct(ANIMATED, f, tmp_path))
    # a retried job renders nothing again; Overwrite=true renders everything again
    again = subprocess.run([OPENJD, "run", str(TEMPLATE), "-p", f"Scene={ANIMATED}", "-p", "Frames=1-6",
                            "-p", "ChunkSize=3", "-p", f"OutputDir={out}", "-p", f"Python={sys.executable}",
                            "-p", f"AddonPath={ROOT}"], capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and len(re.findall(r"rendered 0 frames, skipped 3", again.stdout)) == 2, again.stdout[-2000:]


@pytest.mark.skipif(shutil.which("node") is None, reason="node (Node.js) runs the Flamenco job script")
def test_the_flamenco_jobs_commands_render_in_blender_what_render_renders(bpy_mod, tmp_path):
    """Compile the job with the stand-in Flamenco API, then do what a worker does for each task:
    open the .blend in Blender and run the task's --python-expr with the worker's argv."""
    from tests.farm.test_flamenco import Standin
    blend = tmp_path / "shot.blend"
    code, _, err = run_main("render", "--preset", ANIMATED, "--blend", blend, "--out", tmp_path / "still.exr")
    assert code == 0, err
    out = tmp_path / "flamenco"
    settings = {"frames": "1-5", "chunk_size": 2, "method": "skipping", "spp": "1", "overwrite": False,
                "output_dir": str(out), "blendfile": str(blend)}
    answer = Standin.ask(str(ROOT / "farm" / "flamenco" / "sdf_preview_render.js"), "compile",
                         json.dumps({"name": "sdf", "settings": settings}))
    tasks = answer["tasks"]
    assert len(tasks) == 3
    import bpy
    for task in tasks:
        (cmd,) = task["commands"]
        p = cmd["parameters"]
        argv = ["blender", "-b", "-y", p["blendfile"], *p["args"]]
        expr = p["args"][p["args"].index("--python-expr") + 1]
        bpy.ops.wm.open_mainfile(filepath=p["blendfile"])
        saved = sys.argv
        sys.argv = argv
        try:
            exec(compile(expr, "<python-expr>", "exec"), {})
        finally:
            sys.argv = saved
    assert sorted(p.name for p in out.glob("*.exr")) == [f"frame_{f:04d}.exr" for f in range(1, 6)]
    for f in range(1, 6):
        _same(out / f"frame_{f:04d}.exr", _direct(blend, f, tmp_path))
        _same(out / f"frame_{f:04d}.exr", _direct(ANIMATED, f, tmp_path / "preset"))
