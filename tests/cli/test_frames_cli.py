"""render --frames: one file per frame with Blender's #### naming, the stats beside each, frames
that exist skipped (so an interrupted range renders only what is missing), --overwrite; every bad
argument one line, exit code 2, nothing written."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from addon.core.imagefile import read_image
from tests.helpers import run_main

ROOT = Path(__file__).resolve().parents[2]
ANIMATED = ROOT / "tests" / "fixtures" / "animation" / "moving_ball.json"


def _render(*args):
    return run_main("render", "--preset", ANIMATED, "--no-blender", *args)


@pytest.mark.parametrize("args, fragment", [
    (["--frames", "1-3", "--out", "{d}/frame.exr"], r"needs #### in the file name .*frame_####\.exr"),
    (["--frames", "1-3", "--out", "{d}/f_####.exr", "--stats", "{d}/s.json"], "--stats .* needs ####"),
    (["--frames", "3-1", "--out", "{d}/f_####.exr"], "ends before it starts"),
    (["--frames", "1-3:0", "--out", "{d}/f_####.exr"], "step 0"),
    (["--frames", "x", "--out", "{d}/f_####.exr"], "is not a frame range"),
    (["--frames", "1-3", "--out", "{d}/f_####.tif"], "unsupported extension"),
    (["--out", "{d}/f.exr", "--overwrite"], "only a frame range"),
    (["--frames", "1-2", "--out", "{d}/f_####.exr", "--overwrite=maybe"], "expected true or false"),
])
def test_bad_frame_arguments_are_one_line_and_write_nothing(tmp_path, args, fragment):
    d = tmp_path / "out"
    code, out, err = _render(*[a.format(d=d) for a in args])
    assert code == 2 and err.count("\n") == 1, err
    assert __import__("re").search(fragment, err), err
    assert not d.exists(), "nothing written, not even the folder"


def test_a_blend_needs_blender_and_a_missing_blend_is_one_line(tmp_path):
    code, _, err = _render("--preset", tmp_path / "x.blend", "--out", tmp_path / "x.exr")
    # the later --preset wins: a .blend with --no-blender
    assert code == 2 and "needs Blender; drop --no-blender" in err, err


def test_a_range_names_each_frame_and_writes_its_stats_beside_it(tmp_path):
    code, out, err = _render("--frames", "2-6:2", "--out", tmp_path / "new" / "f_###.png")
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "new").iterdir()) == [
        "f_002.json", "f_002.png", "f_004.json", "f_004.png", "f_006.json", "f_006.png"]
    for f in (2, 4, 6):
        s = json.loads((tmp_path / "new" / f"f_{f:03d}.json").read_text())
        assert s["frame"] == f and s["width"] == 96 and s["steps"]["total"] > 0
    assert "rendered 3 frames (2-6:2)" in out
    # without --frames, a #### names the scene's current frame (a preset starts at its frame_start)
    code, out, err = _render("--out", tmp_path / "still_####.exr", "--stats", tmp_path / "still_####.json")
    assert code == 0, err
    assert (tmp_path / "still_0001.exr").is_file() and json.loads((tmp_path / "still_0001.json").read_text())


def test_frames_that_exist_are_skipped_unless_overwrite(tmp_path):
    pattern = tmp_path / "f_####.exr"
    assert _render("--frames", "1-3", "--out", pattern)[0] == 0
    kept = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in tmp_path.iterdir()}
    first = read_image(tmp_path / "f_0002.exr")
    code, out, err = _render("--frames", "1-4", "--out", pattern)
    assert code == 0, err
    assert "rendered 1 frame (4), skipped 3 that exist (1-3" in out
    assert {n: ((tmp_path / n).stat().st_mtime_ns, (tmp_path / n).read_bytes()) for n in kept} == kept
    code, out, err = _render("--frames", "1-4", "--out", pattern, "--overwrite")
    assert code == 0 and "rendered 4 frames (1-4)" in out, out
    assert all((tmp_path / n).stat().st_mtime_ns != kept[n][0] for n in kept if n.endswith(".exr"))
    again = read_image(tmp_path / "f_0002.exr")      # (the bytes differ: OpenImageIO writes the time, capDate)
    assert all(np.array_equal(first[c], again[c]) for c in first), "the same frame, rendered again"
    code, out, _ = _render("--frames", "1-4", "--out", pattern, "--overwrite=false")
    assert code == 0 and "rendered 0 frames, skipped 4" in out


def test_a_range_killed_half_way_renders_only_the_missing_frames_when_started_again(tmp_path):
    """The range in a separate process, killed (SIGKILL, as a farm kills a task) once its second
    frame is on disk; started again it skips the frames that were written, renders the rest, and
    every frame equals the same range rendered without interruption."""
    args = [sys.executable, "-m", "addon", "render", "--preset", str(ANIMATED), "--no-blender", "--method", "sphere",
            "--spp", "16", "--size", "320x180", "--frames", "1-6"]
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    part = tmp_path / "part"
    proc = subprocess.Popen(args + ["--out", str(part / "frame_####.exr")], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 240
    while not (part / "frame_0002.exr").exists():
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() < deadline, "the range never got to frame 2"
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    from addon.core.fileio import host_name
    (part / f".frame_0006.{host_name()}-{proc.pid}.0123abcd.tmp.exr").write_bytes(b"half")   # as a kill during a write leaves it
    done = sorted(p.name for p in part.glob("frame_*.exr"))
    assert 2 <= len(done) < 6, f"killed half way: {done}"
    print(f"killed with {len(done)} frames written")
    kept = {n: (part / n).stat().st_mtime_ns for n in done}
    again = subprocess.run(args + ["--out", str(part / "frame_####.exr")], cwd=ROOT, env=env, capture_output=True,
                           text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    rendered = [int(line.split()[1].rstrip(":")) for line in again.stdout.splitlines()
                if line.startswith("frame ") and "->" in line]
    assert rendered == [f for f in range(1, 7) if f"frame_{f:04d}.exr" not in done]
    assert {n: (part / n).stat().st_mtime_ns for n in done} == kept, "the frames written before are untouched"
    assert not list(part.glob(".*")), "no half-written temporaries left"
    whole = tmp_path / "whole"
    assert subprocess.run(args + ["--out", str(whole / "frame_####.exr")], cwd=ROOT, env=env, capture_output=True,
                          timeout=300).returncode == 0
    for f in range(1, 7):
        a, b = read_image(part / f"frame_{f:04d}.exr"), read_image(whole / f"frame_{f:04d}.exr")
        assert all(np.array_equal(a[c], b[c]) for c in a), f"frame {f}"
        assert json.loads((part / f"frame_{f:04d}.json").read_text())["frame"] == f
