"""A full disk (issue 24, item 1): every output either lands whole under its name or is not there,
with one line and a non-zero exit, and nothing half-written is left beside it.

The disk is a small tmpfs mounted in a private mount namespace (`unshare -rm`, no root needed),
filled so that a few KiB are free: OpenImageIO's last flush then hits ENOSPC while `write_image` and
`close()` report success, which is how the unverified writes left truncated files under their final
names with exit 0. Where user namespaces are not allowed, the file-size limit (RLIMIT_FSIZE, the
same EFBIG/ENOSPC path through the libraries) stands in (SDF_TEST_NO_UNSHARE=1 forces it)."""
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PRESET = ROOT / "presets" / "primitives.json"
FREE_KIB = 24                       # what the full disk has left: less than any of the files below


def _unshare_works() -> bool:
    if os.environ.get("SDF_TEST_NO_UNSHARE") or shutil.which("unshare") is None:
        return False
    r = subprocess.run(["unshare", "-rm", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt && df /mnt"],
                       capture_output=True)
    return r.returncode == 0


UNSHARE = _unshare_works()


def on_full_disk(tmp_path: Path, argv: list[str], name: str, existing: bytes | None = None):
    """Run `python -m addon ARGV` with its output folder on a disk with FREE_KIB free; ARGV's
    `{d}` is that folder. Returns (exit code, stderr, the folder's files and their bytes)."""
    d = tmp_path / "disk"
    d.mkdir()
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "addon"] + [a.format(d=d) for a in argv]
    keep = tmp_path / "kept"
    keep.mkdir()
    if UNSHARE:
        seed = ""
        if existing:
            (tmp_path / "seed").write_bytes(existing)
            seed = f"cp {tmp_path / 'seed'} {d}/{name} && "
        script = (f"mount -t tmpfs -o size=4m tmpfs {d} && {seed}"
                  f"head -c $(( $(df -k --output=avail {d} | tail -1) * 1024 - {FREE_KIB} * 1024 )) /dev/zero "
                  f"> {d}/.filler 2>/dev/null; {shlex.join(cmd)}; rc=$?; "
                  f"for f in {d}/* {d}/.[!.]*; do [ -e \"$f\" ] && [ \"$f\" != {d}/.filler ] && cp \"$f\" {keep}/; "
                  f"done; exit $rc")
        r = subprocess.run(["unshare", "-rm", "sh", "-c", script], cwd=ROOT, env=env, capture_output=True,
                           text=True, timeout=600)
    else:
        if existing:
            (d / name).write_bytes(existing)
        limit = FREE_KIB * 1024
        pre = (f"import resource, signal, runpy, sys; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
               f"resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit})); "
               f"sys.argv = {cmd[2:]!r}; runpy.run_module('addon', run_name='__main__')")
        r = subprocess.run([sys.executable, "-c", pre], cwd=ROOT, env=env, capture_output=True, text=True,
                           timeout=600)
        for f in d.iterdir():
            shutil.copy(f, keep)
    return r.returncode, r.stderr, {p.name: p.read_bytes() for p in keep.iterdir()}


def _assert_refused(code, err, files, name, existing=None):
    assert code == 2, f"exit {code}: {err}"
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "cannot write" in lines[0] and name in lines[0], err
    if existing is None:
        assert name not in files, f"a truncated {name} was left ({len(files.get(name, b''))} bytes)"
    else:
        assert files.get(name) == existing, "the old file was touched"
    assert not [n for n in files if n != name], f"temporaries left: {sorted(files)}"


@pytest.mark.parametrize("name", ["a.exr", "a.png"])
def test_an_image_on_a_full_disk_is_refused_and_not_left_truncated(tmp_path, name):
    code, err, files = on_full_disk(tmp_path, ["render", "--preset", str(PRESET), "--no-blender", "--size",
                                               "320x180", "--method", "sphere", "--out", "{d}/" + name], name)
    _assert_refused(code, err, files, name)


def test_an_existing_image_stays_as_it_was_when_the_disk_is_full(tmp_path):
    old = b"an earlier render, whatever its bytes"
    code, err, files = on_full_disk(tmp_path, ["render", "--preset", str(PRESET), "--no-blender", "--size",
                                               "320x180", "--method", "sphere", "--out", "{d}/a.exr"], "a.exr",
                                    existing=old)
    _assert_refused(code, err, files, "a.exr", existing=old)


def test_a_vdb_on_a_full_disk_is_refused(tmp_path):
    code, err, files = on_full_disk(tmp_path, ["mesh", "--preset", str(PRESET), "--resolution", "48",
                                               "--out", "{d}/m.vdb"], "m.vdb")
    _assert_refused(code, err, files, "m.vdb")


def test_a_blend_on_a_full_disk_is_refused(tmp_path):
    out = tmp_path / "a.png"
    code, err, files = on_full_disk(tmp_path, ["render", "--preset", str(PRESET), "--size", "64x36", "--method",
                                               "sphere", "--out", str(out), "--blend", "{d}/scene.blend"],
                                    "scene.blend")
    _assert_refused(code, err, files, "scene.blend")


def test_frames_on_a_full_disk_are_not_counted_as_done(tmp_path):
    """The range stops at the frame that does not fit; run again with room it renders that frame."""
    anim = ROOT / "tests" / "fixtures" / "animation" / "moving_ball.json"
    code, err, files = on_full_disk(tmp_path, ["render", "--preset", str(anim), "--no-blender", "--size",
                                               "320x180", "--method", "sphere", "--frames", "1-2",
                                               "--out", "{d}/f_####.exr"], "f_0001.exr")
    assert code == 2 and "cannot write" in err, err
    assert not [n for n in files if n.endswith(".exr")], f"a truncated frame was left: {sorted(files)}"
