"""Progressive refinement: one sample per pass at the positions of the pixel's sample grid, the pre-pass
reused between passes, adds up to the frame rendered with all the samples at once."""
import numpy as np

from addon.core import preset
from addon.core.preview_loop import sample_center
from addon.gpu.settings import method_defaults

SIZE = (64, 36)


def test_sixteen_one_sample_passes_make_the_sixteen_sample_frame(renderer):
    scene = preset.load("primitives")
    settings = method_defaults("skipping")
    full = renderer.render(scene.with_render(spp=16), settings, size=SIZE)
    one = scene.with_render(spp=1)
    acc = np.zeros_like(full.rgba)
    for k in range(16):
        f = renderer.render(one, settings, size=SIZE, sample_center=sample_center(k, 16), filter_side=4,
                            reuse_passes=True)
        if k > 0:
            assert f.stats.pass_ms["prepass"] == 0.0          # the pre-pass ran once
        acc += f.rgba
    acc /= 16
    assert np.abs(acc - full.rgba).max() < 2e-3


def test_reused_passes_give_the_same_frame(renderer):
    scene = preset.load("columns").with_render(spp=1)
    settings = method_defaults("skipping")
    first = renderer.render(scene, settings, size=SIZE)
    again = renderer.render(scene, settings, size=SIZE, reuse_passes=True)
    assert again.stats.pass_ms["prepass"] == 0.0
    assert np.array_equal(first.rgba, again.rgba)
    moved = scene.with_render(shadows=not scene.render.shadows)
    other = renderer.render(moved, settings, size=SIZE, reuse_passes=True)      # another frame: runs it
    assert other.stats.pass_ms["prepass"] > 0.0
