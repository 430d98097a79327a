"""Two writers, one folder (issue 24, items 1 and 6): temporaries are per process and a sweep takes
only a dead process's; a frame another live process is writing is left to it; a frame cut short
is not done; SIGTERM cleans up; `mesh` sweeps its temporaries; a damaged converged cache is a miss."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from addon.core import fileio
from addon.core.imagefile import read_image
from addon.gpu import sequence

ROOT = Path(__file__).resolve().parents[2]
ANIMATED = ROOT / "tests" / "fixtures" / "animation" / "moving_ball.json"
ENV = dict(os.environ, PYTHONPATH=str(ROOT))


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def _temporary(target: Path, pid: int, host: str | None = None) -> Path:
    tmp = target.with_name(f".{target.stem}.{host or fileio.host_name()}-{pid}.0123abcd.tmp{target.suffix}")
    tmp.write_bytes(b"half")
    return tmp


def test_a_sweep_takes_a_dead_writers_temporary_and_leaves_a_live_ones(tmp_path):
    target = tmp_path / "frame_0001.exr"
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        dead_tmp = _temporary(target, _dead_pid())
        live_tmp = _temporary(target, live.pid)
        other_host = _temporary(target, 1, host="some-other-host")   # its process cannot be asked: a day
        assert fileio.remove_stale_temporaries(target) == [dead_tmp]
        assert live_tmp.exists() and other_host.exists()
        fileio.atomic_write_text(target.with_suffix(".json"), "{}")   # another file's write sweeps its own only
        assert live_tmp.exists()
        fileio.atomic_write_bytes(target, b"whole")
        assert target.read_bytes() == b"whole" and live_tmp.exists(), "a live writer's temporary is left alone"
    finally:
        live.kill()
        live.wait()
    fileio.atomic_write_bytes(target, b"again")
    assert not live_tmp.exists(), "once its writer is gone, the next write sweeps it"


def test_temporary_names_are_per_process_and_unique():
    a, b = fileio.temporary_name(Path("x/f.exr")), fileio.temporary_name(Path("x/f.exr"))
    assert a != b and f"-{os.getpid()}." in a and a.startswith(".f.") and a.endswith(".tmp.exr")
    assert fileio.temporary_owner(Path("f.exr"), Path(a)) == (fileio.host_name(), os.getpid())


def test_a_frame_another_live_process_claimed_is_left_to_it(tmp_path, renderer):
    from addon.core import preset
    from addon.gpu.settings import TraceSettings
    pattern = tmp_path / "f_####.png"
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        lock = sequence.lock_path(tmp_path / "f_0002.png")
        lock.write_text(f"{fileio.host_name()} {live.pid}\n")
        dead = sequence.lock_path(tmp_path / "f_0003.png")
        dead.write_text(f"{fileio.host_name()} {_dead_pid()}\n")     # a killed run's claim: taken over
        scene = preset.load(ANIMATED)
        seq = sequence.render_sequence([1, 2, 3], pattern, lambda f: scene, TraceSettings(method="sphere"), renderer,
                                       size=(48, 27))
    finally:
        live.kill()
        live.wait()
    assert seq.rendered == [1, 3] and seq.busy == [2]
    assert "left 1 that another process is writing (2;" in seq.summary()
    assert not (tmp_path / "f_0002.png").exists() and lock.exists()
    assert not dead.exists(), "the dead claim was taken over and released"


def test_a_frame_cut_short_is_not_done(tmp_path, renderer):
    from addon.core import preset
    from addon.gpu.settings import TraceSettings
    scene = preset.load(ANIMATED)
    pattern = tmp_path / "f_####.exr"
    seq = sequence.render_sequence([1, 2], pattern, lambda f: scene, TraceSettings(method="sphere"), renderer,
                                   size=(48, 27))
    assert seq.rendered == [1, 2]
    whole = (tmp_path / "f_0001.exr").read_bytes()
    first = read_image(tmp_path / "f_0001.exr")
    (tmp_path / "f_0001.exr").write_bytes(whole[: len(whole) * 2 // 3])   # as an older version left it
    (tmp_path / "f_0002.json").unlink()                                    # an image without its stats
    seq = sequence.render_sequence([1, 2], pattern, lambda f: scene, TraceSettings(method="sphere"), renderer,
                                   size=(48, 27))
    assert seq.rendered == [1, 2] and seq.skipped == []
    again = read_image(tmp_path / "f_0001.exr")       # whole again (its header's time may differ)
    assert all(np.array_equal(first[c], again[c]) for c in first)
    seq = sequence.render_sequence([1, 2], pattern, lambda f: scene, TraceSettings(method="sphere"), renderer,
                                   size=(48, 27))
    assert seq.skipped == [1, 2]


def test_two_processes_share_one_folder(tmp_path):
    """Two farm tasks given overlapping ranges (1-24 both) into one folder: both exit 0, every
    frame is written once and whole, nothing is left beside the frames."""
    args = [sys.executable, "-m", "addon", "render", "--preset", str(ANIMATED), "--no-blender", "--method",
            "sphere", "--size", "32x18", "--frames", "1-24", "--out", str(tmp_path / "f_####.png")]
    procs = [subprocess.Popen(args, cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=400) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1] for o in outs]
    rendered = [[int(ln.split()[1].rstrip(":")) for ln in o[0].splitlines() if ln.startswith("frame ") and "->" in ln]
                for o in outs]
    assert sorted(rendered[0] + rendered[1]) == list(range(1, 25)), rendered
    for f in range(1, 25):
        read_image(tmp_path / f"f_{f:04d}.png")
        assert json.loads((tmp_path / f"f_{f:04d}.json").read_text())["frame"] == f
    assert not list(tmp_path.glob(".*")), sorted(p.name for p in tmp_path.glob(".*"))


def test_sigterm_ends_with_143_and_leaves_nothing_half_written(tmp_path):
    args = [sys.executable, "-m", "addon", "render", "--preset", str(ANIMATED), "--no-blender", "--method", "sphere",
            "--spp", "16", "--size", "320x180", "--frames", "1-40", "--out", str(tmp_path / "f_####.exr")]
    proc = subprocess.Popen(args, cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 240
    while not (tmp_path / "f_0001.exr").exists():
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline
        time.sleep(0.005)
    time.sleep(0.3)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert "terminated" in err
    assert not list(tmp_path.glob(".*")), sorted(p.name for p in tmp_path.glob(".*"))
    for f in tmp_path.glob("f_*.exr"):
        read_image(f)


def test_mesh_sweeps_a_dead_writers_temporary(tmp_path):
    out = tmp_path / "m.ply"
    stale = _temporary(out, _dead_pid())
    r = subprocess.run([sys.executable, "-m", "addon", "mesh", "--preset", str(ROOT / "presets" / "primitives.json"),
                        "--resolution", "24", "--out", str(out)], cwd=ROOT, env=ENV, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    assert out.is_file() and not stale.exists()


def test_a_damaged_converged_cache_file_is_a_miss(tmp_path, renderer, capsys):
    from addon.core.scene import Scene, make_node
    from addon.eval.converged import ConvergedCache
    scene = Scene(name="s", objects=(make_node("A", "sphere", {"radius": 0.5}),))
    first = ConvergedCache(tmp_path)
    want = first.rgba(renderer, scene, (24, 16), "s")
    (cached,) = tmp_path.glob("*.exr")
    data = cached.read_bytes()
    cached.write_bytes(data[: len(data) // 2])
    again = ConvergedCache(tmp_path)
    got = again.rgba(renderer, scene, (24, 16), "s")
    assert again.rendered == 1 and np.array_equal(got, want)
    assert "rendering it again" in capsys.readouterr().err
    read_image(cached)                                     # and the cache file is whole again


def test_a_claim_is_never_seen_half_written_and_a_killed_claimers_temporary_is_swept(tmp_path):
    """A frame's claim is written whole to a temporary and linked to its name: a claimer killed
    between creating the claim and writing its owner left an empty claim, which the next run had to
    leave alone for a minute (the killed-range test lost a frame to it under load)."""
    import os
    from addon.core.fileio import host_name
    from addon.gpu.sequence import FrameClaim, lock_path
    image = tmp_path / "frame_0003.exr"
    dead = tmp_path / f"..frame_0003.exr.{host_name()}-999999999.0123abcd.tmp.lock"   # no such process
    dead.write_text("half")
    claim = FrameClaim(image)
    assert claim.acquire()
    assert lock_path(image).read_text().split() == [host_name(), str(os.getpid())]
    assert sorted(p.name for p in tmp_path.iterdir()) == [lock_path(image).name], "the temporaries are gone"
    assert not FrameClaim(image).acquire(), "a live claim holds"
    claim.release()
    assert not lock_path(image).exists()
