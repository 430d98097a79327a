"""The interface's live preview, driven by hand in background mode (timers do not run while a
script blocks): the real LivePreview, its scene reader, the image and the handlers, with a
stand-in worker and a driven clock where the test plays a drag, and the real GL thread where it
renders. Also: state that survives save/reopen, undo and a scene switch; a timer that never dies;
export and refresh on the GL thread; the export's file-name check; the world on every version."""
import ctypes
import json
import threading
import types
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from addon.gpu.frame import FrameStats
from tests.helpers import Clock, DrivenWorker, run_live_until

ROOT = Path(__file__).resolve().parents[2]
FRAME_TIME = 0.1         # the stand-in worker's time per frame (driven clock), unless a test sets one


def _load(bpy, name="primitives", size=(32, 18)):
    bpy.ops.sdf.load_preset(filepath=str(ROOT / "presets" / f"{name}.json"))
    s = bpy.context.scene
    s.render.resolution_x, s.render.resolution_y = size
    s.render.resolution_percentage = 100
    s.sdf_preview.resolution_percentage = 100
    return s


@dataclass
class StandInFrame:
    rgba: np.ndarray
    width: int
    height: int
    stats: FrameStats


class StandInWorker(DrivenWorker):
    """One job at a time, each done FRAME_TIME after it was submitted (on the driven clock); the
    pixels hold the x of the object the test drags, as the scene was captured for the job."""

    def __init__(self, clock, frame_time=FRAME_TIME):
        super().__init__(clock, frame_time)
        self.stopped = False
        self.device = "stand-in"

    def render(self, job):
        model, settings, (w, h) = job.payload
        x = min((n for n in model.walk() if n.name.startswith("Sphere")), key=lambda n: n.name).transform.location[0]
        rgba = np.full((h, w, 4), x, np.float32)
        return StandInFrame(rgba, w, h, FrameStats("stand-in", w, h, 1, frame_ms=self.frame_time * 1e3,
                                                   steps_per_pixel=1.0))

    def stop(self):
        self.stopped = True


def _image(bpy):
    from addon.blender.preview import IMAGE_NAME
    img = bpy.data.images[IMAGE_NAME]
    px = np.empty(img.size[0] * img.size[1] * 4, np.float32)
    img.pixels.foreach_get(px)
    return tuple(img.size), px


@pytest.mark.parametrize("frame_time", [0.02, 0.1])
def test_a_drag_shows_a_frame_per_frame_time_and_the_last_edit_promptly(bpy_mod, fresh, frame_time):
    """A 2 s drag with an edit every 30 ms through the real preview code (handler, reader, loop,
    image), the timer every TIMER_S, a stand-in worker taking `frame_time` per frame: a frame per
    frame time (or per edit, where frames are quicker than edits) during the drag; the last edit
    shown within a frame time and a tick where the worker was free for it, and within two frame
    times and a tick where it was busy with the edit before (a frame in flight is never dropped:
    dropping them would show nothing during a drag); then refinement to the panel's samples in an
    image whose size never changes."""
    from addon.blender import preview
    scene = _load(bpy_mod)
    scene.sdf_preview.spp = "4"
    sphere = bpy_mod.data.objects["Sphere"]
    clock = Clock()
    live = preview.LivePreview(worker_factory=lambda: StandInWorker(clock, frame_time), clock=clock)
    shown = []                      # (time, x in the image, accumulated samples)
    real_show = preview.show_pixels

    def record(rgba, width, height, stats=None):
        real_show(rgba, width, height, stats)
        size, px = _image(bpy_mod)
        assert size == (32, 18), "the image never changes size"
        shown.append((clock.t, float(px[0]), stats["accumulated_samples"]))
    preview.show_pixels = record
    saved, preview.live = preview.live, live          # the handlers drive this one
    try:
        live.start()
        tick, every, duration = preview.TIMER_S, 0.03, 2.0
        next_edit, last_edit, last_x = 0.0, None, None
        while clock.t < duration + 1.0:
            if clock.t <= duration + 1e-9 and clock.t >= next_edit - 1e-9:
                sphere.location.x = last_x = round(0.5 + clock.t, 4)
                # what the depsgraph handler gets for a moved object
                preview.on_depsgraph_update(scene, types.SimpleNamespace(updates=[types.SimpleNamespace(id=sphere)]))
                last_edit = clock.t
                next_edit += every
            live.tick()
            clock.t = round(clock.t + tick, 6)
        during = [s for s in shown if s[0] <= duration]
        period = max(frame_time, every)
        assert len(during) >= int(duration / period) - 1, f"{len(during)} frames in a {duration} s drag"
        gaps = np.diff([0.0] + [s[0] for s in during])
        assert gaps.max() <= period + 2 * tick + 1e-6, "a frame at least every frame time (and a tick)"
        final = next(s for s in shown if abs(s[1] - last_x) < 1e-6)
        bound = frame_time + tick if frame_time <= every else 2 * frame_time + tick
        assert final[0] - last_edit <= bound + 1e-6, f"the last edit shown {final[0] - last_edit:.3f} s after it"
        assert shown[-1][1] == pytest.approx(last_x) and shown[-1][2] == 4, "refined to the panel's 4 samples"
        assert [s[2] for s in shown if s[0] > final[0]] == [2, 3, 4]
        assert not live.loop.pending_work()
        # the reader re-read one object per capture, not the scene
        assert live.reader.last_read in (0, 1)
    finally:
        preview.show_pixels = real_show
        preview.live = saved
        live.stop()


def test_the_live_preview_on_the_gl_thread_refines_and_never_compiles_for_a_move(bpy_mod, fresh):
    """The real worker thread (its own EGL context): a first frame, refinement to 4 samples reusing
    the pre-pass, then a move through the handler re-reads one object, re-packs its data, compiles
    nothing and never changes the image's size."""
    from addon.blender import glthread, preview
    scene = _load(bpy_mod, size=(48, 27))
    scene.sdf_preview.spp = "4"
    live = preview.LivePreview()
    saved, preview.live = preview.live, live
    try:
        live.start()

        def run_until(pred):
            run_live_until(live, pred)

        def samples():
            st = preview.last_stats()
            return st.get("accumulated_samples", 0) if st else 0
        run_until(lambda: samples() == 4)
        first = preview.last_stats()
        assert first["device"] == live.worker.device and live.worker.thread.name == glthread.Worker.THREAD_NAME
        assert first["pass_ms"].get("prepass", 0.0) == 0.0, "refinement passes reuse the pre-pass"
        sphere = bpy_mod.data.objects["Sphere"]
        sphere.location.z += 0.3
        preview.on_depsgraph_update(scene, types.SimpleNamespace(updates=[types.SimpleNamespace(id=sphere)]))
        run_until(lambda: live.loop.shown.serial == live.loop.serial and samples() == 4)
        moved = preview.last_stats()
        assert moved["program_compiles"] == first["program_compiles"], "moving an empty compiled a program"
        assert live.reader.last_read == 1
        assert tuple(bpy_mod.data.images[preview.IMAGE_NAME].size) == (48, 27)
        assert not live.error
    finally:
        live.stop()
        preview.live = saved


def _egl_current_context():
    egl = ctypes.CDLL("libEGL.so.1")
    egl.eglGetCurrentContext.restype = ctypes.c_void_p
    return egl.eglGetCurrentContext()


def test_export_and_refresh_run_on_the_gl_thread(bpy_mod, fresh, tmp_path):
    """What the interface's operators queue: the render and the export on the GL thread, the
    calling thread's current GL context (Blender's, in the interface) left as it was."""
    from addon.blender import export, glthread, preview
    scene = _load(bpy_mod)
    before = _egl_current_context()
    try:
        task = preview.refresh_task(scene)
        assert task.done.wait(180) and task.error is None, task.error
        assert task.thread == glthread.Worker.THREAD_NAME != threading.current_thread().name
        assert task.result.width == 32 and task.result.stats.method == "skipping"
        target = tmp_path / "frame.png"
        task = export.export_task(scene, str(target), compare=True)
        assert task.done.wait(300) and task.error is None, task.error
        assert task.thread == glthread.Worker.THREAD_NAME and task.progress == 4
        assert {p.name for p in tmp_path.iterdir()} >= {"frame.png", "frame_sphere.png", "frame_flip.png",
                                                        "frame_metrics.json"}
        # Esc: a cancelled export stops between its steps and says what it wrote
        task = export.export_task(scene, str(tmp_path / "cancel.exr"), compare=True)
        task.cancelled.set()
        assert task.done.wait(300)
        assert task.error is not None and "cancelled" in str(task.error)
        assert _egl_current_context() == before, "the calling thread's GL context was replaced"
    finally:
        preview.stop_live()


def test_export_to_png_through_the_operators_file_name_check(bpy_mod, fresh, tmp_path):
    """The file browser's check (the operator's own): a typed .png stays .png and chooses PNG;
    choosing OpenEXR changes the extension; then the operator writes the PNG."""
    from addon.blender.operators import SDF_OT_export_render
    _load(bpy_mod)
    op = types.SimpleNamespace(filepath=str(tmp_path / "render.png"), file_format="OPEN_EXR",
                               checked_format="OPEN_EXR")
    assert SDF_OT_export_render.check(op, bpy_mod.context) is True
    assert op.filepath.endswith("render.png") and op.file_format == "PNG"
    assert SDF_OT_export_render.check(op, bpy_mod.context) is False        # stable
    op.file_format = "OPEN_EXR"
    SDF_OT_export_render.check(op, bpy_mod.context)
    assert op.filepath.endswith("render.exr")
    op.file_format = "PNG"
    SDF_OT_export_render.check(op, bpy_mod.context)
    assert op.filepath.endswith("render.png")
    nameless = types.SimpleNamespace(filepath=str(tmp_path / "shot"), file_format="PNG", checked_format="PNG")
    SDF_OT_export_render.check(nameless, bpy_mod.context)
    assert nameless.filepath.endswith("shot.png")
    assert bpy_mod.ops.sdf.export_render(filepath=op.filepath, file_format=op.file_format) == {"FINISHED"}
    import OpenImageIO as oiio
    spec = oiio.ImageInput.open(op.filepath).spec()
    assert (spec.width, spec.height, spec.format) == (32, 18, oiio.UINT8)


def _start_stand_in(preview, clock):
    preview.live.worker_factory = lambda: StandInWorker(clock)
    preview.live.clock = clock
    preview.start_live()
    worker = preview.live.worker
    for _ in range(40):
        preview.live.tick()
        clock.t += FRAME_TIME / 4
    return worker


def test_save_and_reopen_with_the_preview_on_leaves_it_off_and_consistent(bpy_mod, fresh, tmp_path):
    from addon.blender import preview, ui
    _load(bpy_mod)
    clock = Clock()
    try:
        worker = _start_stand_in(preview, clock)
        assert preview.is_live() and bpy_mod.app.timers.is_registered(preview._timer)
        preview.set_error(bpy_mod.context.scene, "an old error")
        path = tmp_path / "with_preview.blend"
        bpy_mod.ops.wm.save_as_mainfile(filepath=str(path))
        bpy_mod.ops.wm.open_mainfile(filepath=str(path))
        assert not preview.is_live(), "a reopened file has no preview running"
        assert worker.stopped and preview.live.worker is None
        assert not bpy_mod.app.timers.is_registered(preview._timer)
        assert bpy_mod.context.scene.sdf_preview.last_error == ""
        layout_log = []

        class L:
            def __getattr__(self, name):
                return lambda *a, **kw: L()

            def operator(self, idname, text="", **kw):
                layout_log.append((idname, text))
                return types.SimpleNamespace()
        ui.VIEW3D_PT_sdf_preview.draw(types.SimpleNamespace(layout=L()), bpy_mod.context)
        assert ("sdf.preview_toggle", "Start Preview") in layout_log, "one click starts it again"
        worker = _start_stand_in(preview, clock)
        assert preview.is_live() and preview.last_stats()["accumulated_samples"] >= 1
    finally:
        preview.stop_live()
        preview.live.worker_factory, preview.live.clock = None, __import__("time").perf_counter


def test_undo_and_a_scene_switch_show_the_scene_as_it_is(bpy_mod, fresh):
    from addon.blender import preview
    scene = _load(bpy_mod)
    # a second scene, with its own copy of the preset (its sphere at x = 7)
    other = bpy_mod.data.scenes.new("Other")
    with bpy_mod.context.temp_override(scene=other):
        bpy_mod.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "primitives.json"))
    other.render.resolution_x, other.render.resolution_y = 32, 18
    min((o for o in other.objects if o.name.startswith("Sphere")), key=lambda o: o.name).location.x = 7.0
    assert bpy_mod.context.scene == scene
    clock = Clock()
    sphere = bpy_mod.data.objects["Sphere"]
    sphere.location.x = 1.0
    bpy_mod.ops.ed.undo_push(message="before")
    try:
        _start_stand_in(preview, clock)
        sphere.location.x = 2.0
        bpy_mod.ops.ed.undo_push(message="moved")
        preview.live.edit({"Sphere"})
        for _ in range(20):
            preview.live.tick()
            clock.t += FRAME_TIME / 4
        assert _image(bpy_mod)[1][0] == pytest.approx(2.0)
        bpy_mod.ops.ed.undo()                          # undo_post: read everything again
        assert preview.on_undo_post in bpy_mod.app.handlers.undo_post
        for _ in range(20):
            preview.live.tick()
            clock.t += FRAME_TIME / 4
        assert bpy_mod.data.objects["Sphere"].location.x == pytest.approx(1.0)
        assert _image(bpy_mod)[1][0] == pytest.approx(1.0), "the preview shows the undone scene"
        assert preview.is_live()
        # another scene in the window: the preview follows it (read afresh, no edit noted)
        bpy_mod.context.window.scene = bpy_mod.data.scenes["Other"]
        for _ in range(20):
            preview.live.tick()
            clock.t += FRAME_TIME / 4
        assert _image(bpy_mod)[1][0] == pytest.approx(7.0)
    finally:
        preview.stop_live()
        preview.live.worker_factory, preview.live.clock = None, __import__("time").perf_counter
        bpy_mod.context.window.scene = next(s for s in bpy_mod.data.scenes if s.name != "Other")


def test_an_exception_in_the_timer_is_reported_and_the_timer_goes_on(bpy_mod, fresh):
    from addon.blender import preview
    _load(bpy_mod)
    clock = Clock()
    try:
        _start_stand_in(preview, clock)
        live = preview.live
        good = _image(bpy_mod)[1].copy()

        def broken_read(*a, **kw):
            raise ZeroDivisionError("a bug in reading the scene")
        live.reader.read = broken_read
        live.edit(None)
        interval = live.tick()
        assert interval is not None and interval > 0, "the timer keeps running"
        assert "a bug in reading the scene" in live.error
        assert bpy_mod.context.scene.sdf_preview.last_error == live.error
        np.testing.assert_array_equal(_image(bpy_mod)[1], good), "the last good preview stays"
        # an exception outside the scene reading (here: writing the image) is reported too
        real_show = preview.show_pixels
        preview.show_pixels = lambda *a, **kw: (_ for _ in ()).throw(KeyError("image gone"))
        try:
            live.edit(None)                  # the reader was reset: the next capture reads it all
            for _ in range(10):
                assert live.tick() is not None
                clock.t += FRAME_TIME / 4
            assert "KeyError" in live.error
        finally:
            preview.show_pixels = real_show
        live.edit(None)
        for _ in range(10):
            live.tick()
            clock.t += FRAME_TIME / 4
        assert live.error == "" and bpy_mod.context.scene.sdf_preview.last_error == ""
    finally:
        preview.stop_live()
        preview.live.worker_factory, preview.live.clock = None, __import__("time").perf_counter


@pytest.mark.parametrize("with_world", [False, True])
def test_the_world_keeps_the_presets_strength(bpy_mod, fresh, tmp_path, with_world):
    """On 4.2 and 4.5 `worlds.new` has no node tree: the preset's strength must still hold."""
    from addon.blender.extract import read_scene
    from addon.core import preset
    scene = bpy_mod.context.scene
    scene.world = bpy_mod.data.worlds.new("Bare") if with_world else None
    bpy_mod.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "primitives.json"))
    want = preset.load("primitives").world
    got = read_scene(scene).world
    assert got.strength == pytest.approx(want.strength) and got.color == pytest.approx(want.color)
    out = tmp_path / "saved.json"
    bpy_mod.ops.sdf.save_preset(filepath=str(out))
    assert json.loads(out.read_text())["world"]["strength"] == pytest.approx(0.6)


def test_empties_follow_their_parameters_and_properties_are_described(bpy_mod, fresh):
    from addon.blender.build import display_for
    from addon.blender.properties import PARAM_GROUPS, SDFSceneSettings
    from addon.core import catalog
    from addon.blender import preview
    assert preview.on_depsgraph_display in bpy_mod.app.handlers.depsgraph_update_post
    bpy_mod.ops.sdf.add_primitive(kind="sphere")
    obj = bpy_mod.context.active_object
    edited = types.SimpleNamespace(updates=[types.SimpleNamespace(id=obj)])    # what the depsgraph reports
    obj.sdf.params_sphere.radius = 2.5
    preview.on_depsgraph_display(bpy_mod.context.scene, edited)
    assert obj.empty_display_size == pytest.approx(display_for("sphere", {"radius": 2.5})[1])
    obj.sdf.kind = "box"
    preview.on_depsgraph_display(bpy_mod.context.scene, edited)
    assert obj.empty_display_type == catalog.get("box").display[0]
    for group in (*PARAM_GROUPS, SDFSceneSettings):
        for prop in group.bl_rna.properties:
            if prop.identifier in ("rna_type", "name"):
                continue
            assert prop.description, f"{group.__name__}.{prop.identifier} has no description"
            assert prop.name and prop.name != prop.identifier, f"{group.__name__}.{prop.identifier}: no label"
            if getattr(prop, "subtype", "") == "DISTANCE":
                assert prop.unit == "LENGTH"
    k = next(g for g in PARAM_GROUPS if g.__name__ == "SDF_PG_params_smooth_union").bl_rna.properties["k"]
    assert k.name == "Blend Radius" and k.soft_max <= 10.0 < k.hard_max
    method = SDFSceneSettings.bl_rna.properties["method"]
    assert {i.name for i in method.enum_items} >= {"Inverted Pyramid", "Skipping Spheres"}


def test_load_preset_menu_lists_the_bundled_presets_with_what_to_keep(bpy_mod, fresh):
    from addon.blender import ui
    calls = []

    class L:
        def operator(self, idname, text="", **kw):
            props = types.SimpleNamespace()
            calls.append((idname, text, props))
            return props

        def __getattr__(self, name):
            return lambda *a, **kw: None
    ui.VIEW3D_MT_sdf_presets.draw(types.SimpleNamespace(layout=L()), bpy_mod.context)
    names = [p.preset for idn, _t, p in calls if idn == "sdf.load_bundled_preset"]
    assert sorted(names) == sorted(q.stem for q in (ROOT / "presets").glob("*.json"))
    scene = bpy_mod.context.scene
    scene.render.resolution_x = 1234
    assert bpy_mod.ops.sdf.load_bundled_preset(preset="columns", use_camera=False, use_render=False) == {"FINISHED"}
    assert scene.render.resolution_x == 1234 and scene.camera is not None     # kept (a camera was made: none)
    cam = scene.camera
    assert bpy_mod.ops.sdf.load_bundled_preset(preset="temple", use_camera=False) == {"FINISHED"}
    assert scene.camera == cam and scene.render.resolution_x != 1234


def test_the_panel_says_compiling_while_the_gl_thread_builds_a_program(bpy_mod, fresh):
    """The first frame of a scene compiles its programs on the GL thread, and the renderer says so
    while it does (its passes in its log); the preview's timer hands what the GL thread says to the
    panel at each tick, and nothing once it is done."""
    import time

    from addon.blender import preview
    scene = _load(bpy_mod, "columns", size=(40, 22))
    live = preview.LivePreview()
    saved, preview.live = preview.live, live
    try:
        live.start()
        deadline = time.time() + 180
        while time.time() < deadline and not (preview.last_stats() and live.loop.shown is not None):
            live.tick()
            assert live.compiling_shown == live.compiling or live.compiling == ""
            time.sleep(0.005)
        assert preview.last_stats() is not None, live.error
        passes = {p for p, _ in live.worker.renderer.compile_log}
        assert {"main", "prepass"} <= passes, passes
        live.tick()
        assert live.compiling == "" and live.compiling_shown == ""
    finally:
        live.stop()
        preview.live = saved
    # what the timer does with it, on a GL thread that is compiling
    clock = Clock()
    worker = StandInWorker(clock)
    worker.compiling = "main"
    stand_in = preview.LivePreview(worker_factory=lambda: worker, clock=clock)
    saved, preview.live = preview.live, stand_in
    try:
        stand_in.start()
        stand_in.tick()
        assert stand_in.compiling_shown == "main"
        worker.compiling = ""
        stand_in.tick()
        assert stand_in.compiling_shown == ""
    finally:
        stand_in.stop()
        preview.live = saved


def test_stop_preview_does_not_wait_for_a_frame_in_flight(bpy_mod):
    """Issue 25, item 6: Stop Preview joined the GL thread, blocking the interface while a frame
    finished (3 s at 1080p on a CPU); with wait=False it returns with the thread still busy, and the
    thread ends on its own once the frame is done."""
    import threading as th

    from addon.blender import glthread, preview
    worker = glthread.Worker(0)
    release = th.Event()
    busy = worker.run(lambda renderer, task: release.wait(60))
    worker.stop(wait=False)
    assert worker.thread.is_alive() and not busy.done.is_set()
    release.set()
    worker.thread.join(60)
    assert busy.done.is_set() and not worker.thread.is_alive()
