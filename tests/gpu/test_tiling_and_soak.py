"""Big frames are drawn in tiles (no draw call long enough to trip a driver's watchdog), and a
tiled frame is the untiled one; many renders leave the GL objects and the memory flat."""
import numpy as np

from addon.core import preset
from addon.gpu.settings import ground_truth, method_defaults


def _rss_kib() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4


def test_a_tiled_frame_equals_an_untiled_one(renderer):
    scene = preset.load("sponza")
    size = (70, 50)
    for settings in (ground_truth(), method_defaults("skipping"), method_defaults("ipr")):
        whole = renderer.render(scene, settings.with_(tile_size=1024), size=size)
        tiled = renderer.render(scene, settings.with_(tile_size=16), size=size)
        assert np.array_equal(whole.rgba, tiled.rgba)
        assert np.array_equal(whole.depth, tiled.depth) and np.array_equal(whole.steps, tiled.steps)


def test_many_renders_leave_gl_objects_and_memory_flat(renderer):
    scene = preset.load("columns")
    settings = method_defaults("skipping")
    for i in range(30):                      # warm up: programs, targets, allocator pools
        renderer.render(scene, settings, size=(8 + i % 3, 8))
    objects, rss = renderer.gl_object_count(), _rss_kib()
    for i in range(300):
        moved = scene if i % 2 else scene.with_render(spp=1)
        renderer.render(moved, settings, size=(8 + i % 3, 8))
    assert renderer.gl_object_count() == objects
    assert _rss_kib() - rss < 8 * 1024, "more than 8 MiB grew over 300 renders"
