"""The extension zip: built with Blender's own builder, installed into a Blender that has nothing
else (a temporary HOME, a Python that sees only bpy and what bpy needs), then used: load a preset,
render the preview, move an empty, refresh without a compile, export."""
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

# what the bpy module itself imports; everything else must come from the extension's wheels
BPY_DEPS = ("bpy", "numpy", "numpy.libs", "requests", "charset_normalizer", "idna", "urllib3", "certifi",
            "zstandard", "Cython")

SCRIPT = textwrap.dedent("""
    import json, sys, bpy
    out = {}
    bpy.ops.extensions.package_install_files(filepath=ZIP, repo="user_default", enable_on_install=True)
    import moderngl, OpenImageIO
    out["moderngl"] = moderngl.__file__
    out["oiio"] = OpenImageIO.__file__
    bpy.ops.wm.read_homefile(use_empty=True)      # an empty scene; the extension stays enabled
    out["has_ops"] = hasattr(bpy.ops.sdf, "load_preset")
    bpy.ops.sdf.load_preset(filepath=PRESET)
    scene = bpy.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 64, 36
    bpy.ops.sdf.preview_toggle()
    img = bpy.data.images["SDF Preview"]
    first = json.loads(img["sdf_stats"])
    out["size"] = list(img.size)
    bpy.data.objects["Sphere"].location.x += 0.5
    bpy.ops.sdf.preview_refresh()
    second = json.loads(img["sdf_stats"])
    out["compiles"] = [first["program_compiles"], second["program_compiles"]]
    out["method"] = second["method"]
    bpy.ops.sdf.export_render(filepath=EXPORT)
    addon = next(k for k in bpy.context.preferences.addons.keys() if k.endswith("fast_sdf_preview"))
    out["device_index"] = bpy.context.preferences.addons[addon].preferences.device_index
    from importlib import import_module
    prefs = import_module(addon + ".addon.blender.prefs")
    out["prefs_device_index"] = prefs.device_index()
    print("RESULT " + json.dumps(out))
""")


def _bpy_only_path(tmp: Path) -> Path:
    import numpy  # the venv's site-packages (bpy's __file__ points into Blender's own scripts once loaded)
    site = Path(numpy.__file__).resolve().parents[1]
    farm = tmp / "bpy_only_path"      # not "site": with -S, the cwd would shadow the site module
    farm.mkdir()
    for name in BPY_DEPS:
        src = site / name
        if src.exists():
            (farm / name).symlink_to(src)
    for extra in site.glob("*.so"):
        (farm / extra.name).symlink_to(extra)
    return farm


PLATFORMS = {"linux_x64": "manylinux", "windows_x64": "win_amd64", "macos_arm64": "macosx"}


@pytest.fixture(scope="module")
def extension_zips():
    """`make extension`'s zips, one per platform."""
    version = next(line.split('"')[1] for line in (ROOT / "blender_manifest.toml").read_text().splitlines()
                   if line.startswith("version"))
    r = subprocess.run(["make", "extension"], cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    zips = {plat: ROOT / "dist" / f"fast_sdf_preview-{version}-{plat}.zip" for plat in PLATFORMS}
    for z in zips.values():
        assert z.is_file(), z
    return zips


@pytest.fixture(scope="module")
def extension_zip(extension_zips):
    return extension_zips[{"linux": "linux_x64", "win32": "windows_x64", "darwin": "macos_arm64"}[sys.platform]]


def test_one_zip_per_platform_with_its_wheels_and_only_what_the_extension_imports(extension_zips):
    import zipfile
    for plat, path in extension_zips.items():
        names = zipfile.ZipFile(path).namelist()
        wheels = [n for n in names if n.startswith("wheels/")]
        for pkg in ("moderngl", "glcontext", "openimageio", "flip_evaluator"):
            for tag in ("cp311", "cp313"):
                assert any(pkg in w.lower() and tag in w and PLATFORMS[plat] in w for w in wheels), (plat, pkg, tag)
        others = [w for w in wheels if PLATFORMS[plat] not in w]
        assert not others, f"{plat}: wheels of other platforms {others}"
        assert "blender_manifest.toml" in names and "__init__.py" in names
        assert not any(n.startswith(("tests/", ".venv", "out/", "docs/", "dist/", "farm/", "tools/")) for n in names)
        assert not any(n.startswith("addon/") and n.endswith("__main__.py") for n in names), "the CLI stays out"
        assert not any(n.startswith(("addon/studies/", "addon/commands/")) for n in names), "the studies stay out"
        assert {n for n in names if n.startswith("addon/eval/")} == {
            "addon/eval/__init__.py", "addon/eval/metrics.py", "addon/eval/converged.py"}
        assert not any(n.startswith("addon/blender/studies/") for n in names)
        assert any(n.startswith("presets/") for n in names) and any(n.startswith("shaders/") for n in names)
        manifest = zipfile.ZipFile(path).read("blender_manifest.toml").decode()
        assert f'platforms = ["{plat.replace("_", "-")}"]' in manifest


def test_installs_and_works_in_a_bare_blender(extension_zip, tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    env.update(HOME=str(home), PYTHONPATH=str(_bpy_only_path(tmp_path)), PYTHONNOUSERSITE="1")
    export = tmp_path / "export.exr"
    script = f"ZIP = {str(extension_zip)!r}\nPRESET = {str(ROOT / 'presets' / 'primitives.json')!r}\n" \
             f"EXPORT = {str(export)!r}\n" + SCRIPT
    r = subprocess.run([sys.executable, "-S", "-c", script], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=600)
    line = next((ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")), None)
    assert line, r.stdout[-3000:] + r.stderr[-3000:]
    out = json.loads(line[len("RESULT "):])
    assert str(home) in out["moderngl"] and str(home) in out["oiio"], "imported the bundled wheels"
    assert out["has_ops"] and out["size"] == [64, 36]
    assert out["compiles"][1] == out["compiles"][0], "moving an empty compiled a program"
    assert out["method"] == "skipping"
    assert out["device_index"] == 0 and out["prefs_device_index"] == 0, "the add-on's preferences, with the GPU"
    assert export.is_file() and export.stat().st_size > 1000
