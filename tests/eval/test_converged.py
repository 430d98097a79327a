"""The converged image: made once per scene, shadow setting and size, kept on disk, and the error a
method adds over sphere tracing at the same sample count measured against it."""
import json

import numpy as np

from addon.core import preset
from addon.eval.converged import ConvergedCache, against
from addon.gpu.settings import ground_truth, method_defaults
from tests.helpers import run_main

SIZE = (96, 54)


def test_the_converged_image_is_made_once_and_kept(renderer, tmp_path):
    scene = preset.load("primitives")
    cache = ConvergedCache(tmp_path)
    a = cache.rgba(renderer, scene, SIZE, "primitives")
    assert cache.rendered == 1 and len(list(tmp_path.glob("primitives_96x54_*.exr"))) == 1
    cache.rgba(renderer, scene.with_render(spp=4), SIZE, "primitives")          # any sample count: the same one
    assert cache.rendered == 1
    again = ConvergedCache(tmp_path)                                             # a later run reads the file
    b = again.rgba(renderer, scene, SIZE, "primitives")
    assert again.rendered == 0 and np.allclose(a, b, atol=1e-6)
    ConvergedCache(tmp_path).rgba(renderer, scene.with_render(shadows=False), SIZE, "primitives")
    assert len(list(tmp_path.glob("*.exr"))) == 2                               # another frame, another image


def test_a_one_sample_frame_no_longer_aliases_against_the_converged_image(renderer):
    """The far checker of Primitives, box-filtered over each sample's footprint: 1 spp sphere tracing
    was 24.9 dB against the converged image at 480x270 before; the filter brings it past 30 dB."""
    scene = preset.load("primitives").with_render(shadows=False)
    size = (240, 135)
    conv = ConvergedCache().rgba(renderer, scene, size)
    one = renderer.render(scene.with_render(spp=1), ground_truth(), size=size)
    assert against(conv, one.rgba)["psnr"] >= 30.0


def test_a_near_checker_stays_sharp(renderer):
    """Seen from close by, a square spans many pixels: the filter must not blur it (against the
    converged image, as good as a checker-free plane would be)."""
    from addon.core.scene import Camera, Light, Material, RenderSettings, Scene, make_node
    plane = make_node("floor", "plane", material=Material(checker_size=0.5, checker_color=(0.05, 0.05, 0.05)))
    scene = Scene(camera=Camera(location=(0, -2, 1.5), rotation_euler=(0.7, 0, 0.3)), objects=(plane,),
                  lights=(Light(type="SUN"),), render=RenderSettings(shadows=False))
    conv = ConvergedCache().rgba(renderer, scene, SIZE)
    one = renderer.render(scene, ground_truth(), size=SIZE)
    m = against(conv, one.rgba)
    assert m["psnr"] >= 28.0
    # the squares are still there: dark and light pixels both, not a grey blur
    lum = one.rgba[..., :3].mean(axis=-1)
    assert (lum < 0.2 * lum.max()).mean() > 0.2 and (lum > 0.6 * lum.max()).mean() > 0.2


def test_accelerated_shadows_add_nothing_at_four_samples(renderer):
    """Each sample of a supersampled pixel traces its own shadow (skipping only what its texel's ray
    proved clear): the error against the converged image is sphere tracing's."""
    scene = preset.load("columns").with_render(spp=4, shadows=True)
    conv = ConvergedCache().rgba(renderer, scene, SIZE)
    sphere = against(conv, renderer.render(scene, ground_truth(), size=SIZE).rgba)
    skipping = against(conv, renderer.render(scene, method_defaults("skipping"), size=SIZE).rgba)
    assert sphere["psnr"] - skipping["psnr"] <= 0.2
    assert skipping["flip"] <= 1.03 * sphere["flip"]


def test_render_converged_and_compare_against_it(tmp_path):
    conv, ref, test = tmp_path / "c.exr", tmp_path / "r.exr", tmp_path / "t.exr"
    common = ["--preset", "columns", "--no-blender", "--size", "64x36", "--no-shadows"]
    assert run_main("render", *common, "--converged", "--out", conv, "--stats", tmp_path / "c.json")[0] == 0
    stats = json.loads((tmp_path / "c.json").read_text())
    assert stats["spp"] == 16 and stats["settings"]["hit_eps"] == 0.01 and stats["settings"]["max_steps"] == 4096
    assert run_main("render", *common, "--method", "sphere", "--out", ref)[0] == 0
    assert run_main("render", *common, "--method", "skipping", "--out", test)[0] == 0
    code, out, err = run_main("compare", ref, test, "--converged", conv, "--json")
    assert code == 0, err
    data = json.loads(out)
    c = data["converged"]
    assert c["added_psnr_db"] == c["ref"]["psnr"] - c["test"]["psnr"] and 0 < c["ref"]["flip"] < 0.2
    code, out, err = run_main("compare", ref, test, "--converged", conv)
    assert code == 0 and "adds" in out
    small = tmp_path / "s.exr"
    assert run_main("render", "--preset", "columns", "--no-blender", "--size", "32x18", "--out", small)[0] == 0
    code, _, err = run_main("compare", ref, test, "--converged", small)
    assert code == 2 and err.count("\n") == 1 and "--converged" in err
