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
            r.render(scene, size=(64, 36))                      # compile first, untimed
            t0 = time.perf_counter()
            frame = r.render(scene, size=(480, 270))
            result["frame_s"] = time.perf_counter() - t0
            result["stats"] = frame.stats
        finally:
            r.release()
            done.set()

    t = threading.Thread(target=work)
    t.start()
    stalls, last = [], time.perf_counter()
    while not done.is_set():
        time.sleep(0.002)
        now = time.perf_counter()
        stalls.append(now - last)
        last = now
    t.join()
    frame_s = result["frame_s"]
    assert frame_s > 0.1, "the frame must take long enough to tell a stall from scheduling noise"
    assert max(stalls) < frame_s / 3, (f"the main thread stalled {max(stalls) * 1e3:.0f} ms while a "
                                       f"{frame_s * 1e3:.0f} ms frame rendered")
