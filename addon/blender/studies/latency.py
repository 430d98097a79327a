"""Edit latency of the live preview, measured through the interface's own code in headless
Blender (`python -m addon latency`; the scenes and the table are studies/latency.py's)."""
from __future__ import annotations

import statistics
import time

from ...core.catalog import PRIMITIVE


def _moved_object(bpy, model):
    """The empty an edit moves (along x): the first primitive of the scene that such a move changes
    (not the ground plane)."""
    names = [n.name for n in model.walk() if n.spec.category == PRIMITIVE and 0 not in n.spec.invariant_axes]
    return bpy.data.objects[names[0]]


def measure(scenes, spp: int, edits: int, timeout_s: float = 900.0, progress=print) -> list[dict]:
    """`scenes`: (key, scene model, frame size) for each scene, made by the study
    (studies/latency.py: the presets and its many-primitive scene, which it gives a smaller frame)."""
    import bpy

    from ...core import codegen
    from .. import preview
    from ..build import build_scene
    from ..extract import SceneReader
    from ..headless import fresh_scene

    rows = []
    for name, model, frame_size in scenes:
        scene = fresh_scene()
        build_scene(model, scene)
        scene.render.resolution_x, scene.render.resolution_y = frame_size
        scene.render.resolution_percentage = 100
        scene.sdf_preview.resolution_percentage = 100
        scene.sdf_preview.spp = str(spp)
        obj = _moved_object(bpy, model)
        live = preview.LivePreview()
        saved, preview.live = preview.live, live
        try:
            live.start()

            def wait(pred, what):
                deadline = time.perf_counter() + timeout_s
                while not pred():
                    if time.perf_counter() > deadline:
                        raise TimeoutError(f"{name}: no {what} within {timeout_s:.0f} s ({live.error})")
                    if live.error:
                        raise RuntimeError(f"{name}: {live.error}")
                    live.tick()
                    time.sleep(preview.TIMER_S)

            def shown_edit():
                return live.loop.shown.serial == live.loop.serial

            wait(lambda: shown_edit() and live.loop.shown.passes >= spp, "first refined image")
            samples = []
            for k in range(edits):
                obj.location.x += 0.01 if k % 2 == 0 else -0.01
                shows_before = len(live.capture_ms)
                t0 = time.perf_counter()
                preview.on_depsgraph_update(scene, _Updates(obj))          # the handler submits at once
                wait(shown_edit, "image of the edit")
                t_first = time.perf_counter() - t0
                first = live.loop.shown.stats.to_dict()
                wait(lambda: shown_edit() and live.loop.shown.passes >= spp, "full-quality image")
                t_full = time.perf_counter() - t0
                assert len(live.capture_ms) == shows_before + 1, "one capture per edit"
                samples.append({"first_ms": t_first * 1e3, "full_ms": t_full * 1e3,
                                "read_ms": live.capture_cpu_ms[-1], "read_wall_ms": live.capture_ms[-1],
                                "prepare_ms": first["prepare_cpu_ms"], "prepare_wall_ms": first["prepare_ms"],
                                "code_generated": first["code_generated"], "nodes_repacked": first["nodes_repacked"],
                                "reader": live.reader.last_read, "frame_ms": first["frame_ms"],
                                "call_ms": first.get("call_ms", 0.0), "show_ms": live.show_ms[-1]})
            # what the same edit cost before: the whole scene read, flattened, generated and packed
            before = []
            for _ in range(3):
                c0 = time.thread_time()
                m = SceneReader().read(scene)
                gen = codegen.generate(m)
                gen.pack(m)
                before.append((time.thread_time() - c0) * 1e3)
            med = {k: statistics.median(s[k] for s in samples) for k in
                   ("first_ms", "full_ms", "read_ms", "prepare_ms", "frame_ms", "call_ms", "show_ms")}
            row = {"scene": model.name, "key": name, "nodes": model.node_count, "width": frame_size[0],
                   "height": frame_size[1],
                   "spp": spp, "edits": edits, "device": live.device,
                   **{f"{k}_median": v for k, v in med.items()},
                   "outside_gl_ms_median": statistics.median(s["read_ms"] + s["prepare_ms"] for s in samples),
                   "outside_gl_ms_max": max(s["read_ms"] + s["prepare_ms"] for s in samples),
                   "full_rebuild_ms_median": statistics.median(before),
                   "code_generated": any(s["code_generated"] for s in samples),
                   "nodes_repacked_max": max(s["nodes_repacked"] for s in samples),
                   "objects_read_max": max(s["reader"] if isinstance(s["reader"], int) else 10 ** 9 for s in samples),
                   "samples": samples}
            rows.append(row)
            progress(f"{model.name}: first image {med['first_ms']:.0f} ms, full quality {med['full_ms']:.0f} ms, "
                     f"outside GL {row['outside_gl_ms_median']:.2f} ms (was {row['full_rebuild_ms_median']:.0f} ms)")
        finally:
            live.stop()
            preview.live = saved
    return rows


class _Updates:
    """What the depsgraph handler is given for a moved object."""

    def __init__(self, obj):
        self.updates = [type("Update", (), {"id": obj})()]


