"""A renderer on one thread leaves the others running: waiting for the GPU (on llvmpipe, for the
CPU cores to shade the frame) lets go of Python's GIL, so Blender's interface stays live while the
preview's GL thread renders. moderngl's own finish() holds the GIL: with it the main thread below
stalls for the whole frame."""
import threading
import time

from addon.core import preset
from addon.gpu.renderer import Renderer


def test_the_main_thread_runs_while_another_thread_renders():
    done = threading.Event()
    result = {}

    def work():
        r = Renderer()
        try:
            scene = preset.load("sponza").with_render(spp=4)
            # compile first, untimed, at the timed size: llvmpipe builds a shader variant for the
            # textures it meets at the first draw, in the draw call, which holds the GIL (with Mesa's
            # disk cache cold, as on a fresh machine, that variant took seconds)
            r.render(scene, size=(480, 270))
            t0 = time.perf_counter()
            frame = r.render(scene, size=(480, 270))
            result["window"] = (t0, time.perf_counter())
            result["frame_s"] = time.perf_counter() - t0
            result["stats"] = frame.stats
        finally:
            r.release()
            done.set()

    t = threading.Thread(target=work)
    t.start()
    gaps, last = [], time.perf_counter()
    while not done.is_set():
        time.sleep(0.002)
        now = time.perf_counter()
        gaps.append((last, now))
        last = now
    t.join()
    frame_s = result["frame_s"]
    # the main thread's gaps while the timed frame rendered (compiling, before it, holds the GIL: a cold
    # Mesa disk cache makes that last long, and it is not what is measured here)
    t0, t1 = result["window"]
    stalls = [b - a for a, b in gaps if b > t0 and a < t1]
    assert frame_s > 0.1, "the frame must take long enough to tell a stall from scheduling noise"
    assert max(stalls) < frame_s / 3, (f"the main thread stalled {max(stalls) * 1e3:.0f} ms while a "
                                       f"{frame_s * 1e3:.0f} ms frame rendered")
