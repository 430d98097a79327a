"""The command line of the contract: render, compare; every bad input is one line and exit code 2."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from addon.core.imagefile import EXR_CHANNELS, read_image
from tests.helpers import run_main

BAD = Path(__file__).resolve().parents[1] / "fixtures" / "bad_presets"
EXPECTED = json.loads((BAD / "expected.json").read_text())
STATS_KEYS = {"method", "width", "height", "spp", "frame_ms", "steps", "steps_per_pixel", "program_compiles", "device"}


def test_render_exr_and_stats_through_blender(cli, tmp_path):
    exr, stats = tmp_path / "x.exr", tmp_path / "s.json"
    r = cli("render", "--preset", "primitives", "--method", "sphere", "--size", "64x36", "--out", exr, "--stats", stats)
    assert r.returncode == 0, r.stderr
    import OpenImageIO as oiio
    spec = oiio.ImageInput.open(str(exr)).spec()
    assert tuple(spec.channelnames) == EXR_CHANNELS and (spec.width, spec.height) == (64, 36)
    s = json.loads(stats.read_text())
    assert STATS_KEYS <= set(s)
    assert set(s["steps"]) >= {"prepass", "primary", "shadow", "total"}
    assert s["steps"]["total"] == pytest.approx(s["steps"]["prepass"] + s["steps"]["primary"] + s["steps"]["shadow"])
    assert s["steps_per_pixel"] == pytest.approx(s["steps"]["total"] / (64 * 36))
    img = read_image(exr)
    assert img["steps"].sum() == pytest.approx(s["steps"]["primary"])
    sky = img["Z"] >= 1e10
    assert sky.any() and (~sky).any()


def test_png_and_direct_path_agree(tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    assert run_main("render", "--preset", "primitives", "--method", "sphere", "--size", "48x27", "--out", a)[0] == 0
    assert run_main("render", "--preset", "primitives", "--method", "sphere", "--size", "48x27", "--out", b,
                    "--no-blender")[0] == 0
    assert np.array_equal(read_image(a)["rgb"], read_image(b)["rgb"])
    code, out, _ = run_main("compare", a, b, "--json")
    assert code == 0 and json.loads(out)["psnr_infinite"] is True


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_preset_exit_2_one_line(tmp_path, name):
    out = tmp_path / "x.png"
    code, _, err = run_main("render", "--preset", BAD / name, "--no-blender", "--out", out)
    assert code == 2
    assert err.count("\n") == 1 and EXPECTED[name] in err and name in err
    assert not out.exists()


def test_an_object_that_cannot_be_traced_is_one_line_naming_file_and_object(tmp_path):
    """A well-formed preset whose torus is scaled 1e8:1 (issue 24, item 8): found when the scene is
    flattened, refused with the file and the object named, and nothing written."""
    src = BAD.parent / "unrenderable" / "stretched_scale.json"
    out = tmp_path / "x.png"
    code, _, err = run_main("render", "--preset", src, "--no-blender", "--out", out)
    assert code == 2 and err.count("\n") == 1 and not out.exists()
    assert f"{src}: object 'Ring': its scale (with its parents') stretches one axis 1e+08 times another" in err


def test_bad_preset_through_blender_is_one_line_too(cli, tmp_path):
    r = cli("render", "--preset", BAD / "unknown_kind.json", "--out", tmp_path / "x.png")
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "unknown kind 'blob'" in r.stderr


@pytest.mark.parametrize("args, fragment", [
    (["--method", "warp"], "invalid choice: 'warp'"),
    (["--size", "64by36"], "size must be WIDTHxHEIGHT"),
    (["--size", "0x36"], "outside 1x1"),
    (["--spp", "3"], "invalid choice: 3"),
    (["--out", "x.jpg"], "unsupported extension '.jpg'"),
    (["--out", "/no/such/folder/x.png"], "does not exist"),
    (["--stats", "/no/such/folder/s.json"], "does not exist"),
    (["--preset", "no_such_preset"], "preset 'no_such_preset' not found"),
    (["--max-steps", "0"], "max_steps is 0, below its minimum 1"),
    (["--lowres-factor", "9"], "lowres_factor is 9, above its maximum 8"),
    (["--head-start", "magic"], "invalid choice: 'magic'"),
])
def test_bad_arguments_exit_2_one_line(tmp_path, args, fragment):
    argv = ["render", "--preset", "primitives", "--no-blender", "--size", "8x8", "--out", tmp_path / "x.png"]
    for i in range(0, len(args), 2):
        if args[i] in argv:
            argv[argv.index(args[i]) + 1] = args[i + 1]
        else:
            argv += args[i:i + 2]
    code, _, err = run_main(*argv)
    assert code == 2, err
    assert err.count("\n") == 1 and fragment in err


def _unwritable_folder(tmp_path):
    """A folder this process cannot write into (root ignores modes, but not /proc)."""
    if os.geteuid() == 0:
        return Path("/proc/self")
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    return locked


def test_unwritable_output_is_refused_and_existing_files_stay(tmp_path):
    folder = _unwritable_folder(tmp_path)
    code, _, err = run_main("render", "--preset", "primitives", "--no-blender", "--size", "8x8", "--out", folder / "x.png")
    assert code == 2 and err.count("\n") == 1 and "not writable" in err
    target = tmp_path / "keep.png"
    target.write_bytes(b"precious")
    # a render that fails half way (a bad preset) never touches the existing output
    code, _, _ = run_main("render", "--preset", BAD / "truncated.json", "--no-blender", "--out", target)
    assert code == 2 and target.read_bytes() == b"precious"


def test_failed_write_leaves_no_partial_file(tmp_path):
    from addon.core.errors import OutputError
    from addon.core.fileio import atomic_write
    target = tmp_path / "out.exr"
    target.write_bytes(b"old")

    def explode(tmp):
        tmp.write_bytes(b"half")
        raise OSError(28, "No space left on device")
    with pytest.raises(OutputError, match="No space left"):
        atomic_write(target, explode)
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.exr"]
    if os.geteuid() == 0 and Path("/sys").is_dir():
        with pytest.raises(OutputError, match="cannot write into /sys"):
            atomic_write(Path("/sys/x.exr"), lambda tmp: None)


def test_compare_reports_all_metrics(tmp_path):
    ref, test = tmp_path / "ref.exr", tmp_path / "test.exr"
    run_main("render", "--preset", "primitives", "--method", "sphere", "--no-blender", "--size", "40x24", "--out", ref)
    run_main("render", "--preset", "primitives", "--method", "sphere", "--no-blender", "--size", "40x24", "--out", test,
             "--max-steps", "8")
    code, out, _ = run_main("compare", ref, test, "--json")
    m = json.loads(out)
    assert code == 0 and {"psnr", "ssim", "flip", "missed_pixels"} <= set(m)
    assert m["missed_pixels"] > 0 and m["psnr"] < 60
    code, out, _ = run_main("compare", ref, test)
    assert code == 0 and "PSNR" in out and "missed" in out


@pytest.mark.parametrize("files, fragment", [
    (("missing.exr", "missing.exr"), "no such file"),
    (("notimage.exr", "notimage.exr"), "cannot read as an image"),
])
def test_compare_bad_files(tmp_path, files, fragment):
    (tmp_path / "notimage.exr").write_text("not an image")
    code, _, err = run_main("compare", *(tmp_path / f for f in files))
    assert code == 2 and err.count("\n") == 1 and fragment in err


def test_ablation_switches_are_recorded_in_the_stats(tmp_path):
    stats = tmp_path / "s.json"
    code, _, err = run_main("render", "--preset", "columns", "--no-blender", "--size", "32x18", "--out",
                            tmp_path / "x.png", "--stats", stats, "--head-start", "paper", "--no-scaling",
                            "--no-early-termination", "--lowres-factor", "8")
    assert code == 0, err
    s = json.loads(stats.read_text())["settings"]
    assert (s["head_start"], s["scaling"], s["early_termination"], s["lowres_factor"]) == ("paper", False, False, 8)
    from addon.__main__ import build_parser
    helptext = build_parser()._subparsers._group_actions[0].choices["render"].format_help()
    assert "--no-scaling" in helptext and "--no-early-termination" in helptext


def test_culling_and_bounds_are_switches_of_the_command_line(tmp_path):
    for extra in ([], ["--cull", "--bounds"]):
        stats = tmp_path / f"s{len(extra)}.json"
        code, _, err = run_main("render", "--preset", "columns", "--no-blender", "--size", "32x18", "--out",
                                tmp_path / f"x{len(extra)}.png", "--stats", stats, *extra)
        assert code == 0, err
        s = json.loads(stats.read_text())["settings"]
        assert (s["cull"], s["bounds"]) == ((True, True) if extra else (False, False))


def test_early_epsilon_in_footprints_changes_the_prepass_and_is_recorded(tmp_path):
    def prepass(*extra):
        stats = tmp_path / "s.json"
        code, _, err = run_main("render", "--preset", "sponza", "--no-blender", "--size", "64x36", "--out",
                                tmp_path / "x.png", "--stats", stats, "--head-start", "paper", "--no-shadows", *extra)
        assert code == 0, err
        s = json.loads(stats.read_text())
        return s["steps"]["prepass"], s["settings"]
    absolute, _ = prepass()
    loose, s = prepass("--early-eps-footprint", "8")
    assert s["early_eps_footprint"] == 8.0
    assert loose < absolute                     # 8 low-res footprints: much looser than 5 cm here
    code, _, err = run_main("render", "--preset", "sponza", "--no-blender", "--out", tmp_path / "y.png",
                            "--early-eps-footprint", "-1")
    assert code == 2 and "early_eps_footprint" in err and err.count("\n") == 1


def test_preview_command_uses_the_operators_headless(cli, tmp_path):
    out = tmp_path / "p.png"
    r = cli("preview", "--preset", "sponza", "--size", "40x24", "--out", out)
    assert r.returncode == 0, r.stderr
    assert "SDF Preview 40x24 (skipping)" in r.stdout
    assert read_image(out)["rgb"].shape == (24, 40, 3)
    bad = cli("preview", "--preset", "tests/fixtures/bad_presets/unknown_kind.json", "--out", out)
    assert bad.returncode == 2 and "unknown kind 'blob'" in bad.stderr and bad.stderr.count("\n") == 1


def test_a_shader_that_fails_to_compile_is_one_line_with_file_and_line(cli, tmp_path):
    import shutil
    shaders = tmp_path / "shaders"
    shutil.copytree(Path(__file__).resolve().parents[2] / "shaders", shaders)
    lib = shaders / "lib" / "shading.glsl"
    lines = lib.read_text().splitlines()
    line_no = next(i for i, ln in enumerate(lines, 1) if "vec3 shade(" in ln) + 2
    lines.insert(line_no - 1, "    float broken = undefined_symbol;")
    lib.write_text("\n".join(lines) + "\n")
    import subprocess
    import sys
    root = Path(__file__).resolve().parents[2]
    env = dict(os.environ, PYTHONPATH=str(root), FAST_SDF_SHADER_DIR=str(shaders))
    r = subprocess.run([sys.executable, "-m", "addon", "render", "--preset", "primitives", "--no-blender", "--size",
                        "8x8", "--out", str(tmp_path / "x.png")], cwd=root, env=env, capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert f"shaders/lib/shading.glsl:{line_no}:" in r.stderr and "undefined_symbol" in r.stderr
    assert not (tmp_path / "x.png").exists()


def test_demo_renders_with_skipping_through_blender_and_prints_its_psnr(cli, tmp_path):
    """What `make demo` runs, on a small frame."""
    r = cli("demo", "--size", "96x54", "--out-dir", tmp_path)
    assert r.returncode == 0, r.stderr
    line = r.stdout.strip().splitlines()[-1]
    assert line.startswith("skipping 96x54:") and "PSNR" in line and "vs sphere" in line
    stats = json.loads((tmp_path / "demo.json").read_text())
    assert stats["method"] == "skipping" and stats["steps"]["prepass"] > 0
    assert stats["metrics"]["psnr"] > 30
    assert read_image(tmp_path / "demo.exr")["rgb"].shape[:2] == (54, 96)
    assert (tmp_path / "demo.png").stat().st_size > 0
    # warm frames timed, the first frames beside them, and the picture that shows the comparison
    assert "a warm frame" in line and "the first" in line and "first frames" in line
    assert read_image(tmp_path / "demo_compare.png")["rgb"].shape[0] > 0


def test_no_gl_context_says_what_to_install():
    root = Path(__file__).resolve().parents[2]
    env = dict(os.environ, PYTHONPATH=str(root), __EGL_VENDOR_LIBRARY_FILENAMES="/nonexistent/vendor.json")
    r = subprocess.run([sys.executable, "-m", "addon", "render", "--preset", "primitives", "--no-blender",
                        "--size", "8x8", "--out", "/tmp/never.png"], cwd=root, env=env, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "no OpenGL 4.1 context" in r.stderr and "install" in r.stderr
