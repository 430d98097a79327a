"""Animation in Blender: a preset's keys become F-curves that Blender evaluates to the same bits as
core/animation.py; every frame of an animated preset, and of a .blend with Bezier keys and a
driver, renders the pose of that frame (against the scene posed by hand); the live preview
follows the timeline and drops frames rather than falling behind; sdf.render_frames."""
import copy
import json
from pathlib import Path

import numpy as np
import pytest

from addon.core.imagefile import read_image
from tests.blender.test_live_preview import StandInWorker
from tests.helpers import Clock, run_main

ROOT = Path(__file__).resolve().parents[2]
ANIMATED = ROOT / "tests" / "fixtures" / "animation" / "moving_ball.json"


def _same_image(a, b):
    ia, ib = read_image(a), read_image(b)
    assert set(ia) == set(ib)
    for ch in ia:
        assert np.array_equal(ia[ch], ib[ch]), f"{Path(a).name} and {Path(b).name} differ in {ch}"


def _static(raw, where: Path, values: dict) -> Path:
    """The animated preset with its keys taken out and `values` written in by hand:
    {("objects", i, key) or ("camera", key) or ("lights", i, key): value}."""
    raw = copy.deepcopy(raw)
    raw["camera"].pop("animation", None)
    for entry in raw["lights"] + raw["objects"]:
        entry.pop("animation", None)
    raw["render"].pop("frame_start", None)
    raw["render"].pop("frame_end", None)
    for path, value in values.items():
        d = raw[path[0]] if path[0] == "camera" else raw[path[0]][path[1]]
        *heads, last = path[1:] if path[0] == "camera" else path[2:]
        for h in heads:
            d = d.setdefault(h, {})
        d[last] = value
    where.write_text(json.dumps(raw))
    return where


def test_blender_evaluates_linear_and_constant_keys_to_the_same_bits(bpy_mod, fresh):
    """Random keys at fractional frames, evaluated by Blender at whole frames and subframes, and by
    core/animation.py (what --no-blender renders): every component equal, bit for bit."""
    from addon.blender.build import build_scene
    from addon.core import animation, preset
    rng = np.random.default_rng(7)
    objects = []
    for i, interp in enumerate(["LINEAR", "CONSTANT", "LINEAR"]):
        frames = np.cumsum(rng.uniform(0.3, 4.0, 6)) - 2.0
        keys = [[round(float(f), 3), [float(v) for v in rng.normal(0, 3, 3)]] for f in frames]
        objects.append({"name": f"O{i}", "kind": "sphere", "animation": {
            "location": {"keys": keys, "interpolation": interp},
            "params.radius": {"keys": [[k[0], abs(k[1][0]) + 0.1] for k in keys], "interpolation": interp}}})
    model = preset.from_dict({"format": "sdf-preview-preset", "version": 1, "camera": {}, "objects": objects})
    scene = bpy_mod.context.scene
    build_scene(model, scene)
    checked = 0
    for t in np.arange(-3.0, 22.0, 0.25):
        frame, sub = int(np.floor(t)), float(t - np.floor(t))
        scene.frame_set(frame, subframe=sub)
        want = animation.pose(model, float(t))
        for node in want.walk():
            obj = bpy_mod.data.objects[node.name]
            got_loc = np.array(obj.location, np.float32)
            assert np.array_equal(got_loc, np.array(node.transform.location, np.float32)), (node.name, t)
            assert np.float32(obj.sdf.params_sphere.radius) == np.float32(node.param_dict["radius"]), (node.name, t)
            checked += 4
    assert checked == 100 * 3 * 4


def test_every_frame_of_an_animated_preset_is_that_frames_pose(bpy_mod, fresh, tmp_path):
    """render --frames 1-6 through Blender (and --no-blender) against six still presets posed by hand."""
    code, out, err = run_main("render", "--preset", ANIMATED, "--frames", "1-6", "--out", tmp_path / "a" / "frame_####.exr")
    assert code == 0, err
    code, _, err = run_main("render", "--preset", ANIMATED, "--frames", "1-6", "--no-blender",
                            "--out", tmp_path / "n" / "frame_####.exr")
    assert code == 0, err
    raw = json.loads(ANIMATED.read_text())
    for f in range(1, 7):
        k = f - 1
        still = _static(raw, tmp_path / f"still_{f}.json", {
            ("objects", 1, "location"): [-1.5 + 0.5 * k, 0, 1], ("objects", 1, "params", "radius"): 0.75 + 0.125 * k,
            ("objects", 2, "material", "color"): [0.2, 0.4, 0.8] if f < 4 else [0.9, 0.8, 0.1],
            ("camera", "lens"): 40 + k, ("lights", 0, "energy"): 3 + 0.25 * k})
        code, _, err = run_main("render", "--preset", still, "--out", tmp_path / f"still_{f}.exr")
        assert code == 0, err
        _same_image(tmp_path / "a" / f"frame_{f:04d}.exr", tmp_path / f"still_{f}.exr")
        _same_image(tmp_path / "n" / f"frame_{f:04d}.exr", tmp_path / f"still_{f}.exr")
        stats = json.loads((tmp_path / "a" / f"frame_{f:04d}.json").read_text())
        assert stats["frame"] == f and stats["width"] == 96
    first, last = read_image(tmp_path / "a" / "frame_0001.exr"), read_image(tmp_path / "a" / "frame_0006.exr")
    assert np.abs(first["rgb"] - last["rgb"]).mean() > 0.01, "the frames differ: the ball moved"


def test_a_blend_with_bezier_keys_and_a_driver_renders_each_frames_pose(bpy_mod, fresh, tmp_path):
    """A .blend made in Blender: the ball keyed with Blender's default (Bezier) keys, its radius
    driven by the frame; `render --preset x.blend --frames` against stills posed with the values
    Blender's F-curve and the driver give at each frame."""
    from addon.blender.build import build_scene
    from addon.blender.headless import save_blend
    from addon.core import preset
    raw = json.loads(ANIMATED.read_text())
    base = _static(raw, tmp_path / "base.json", {})
    build_scene(preset.load(base), bpy_mod.context.scene)
    scene = bpy_mod.context.scene
    scene.frame_start, scene.frame_end = 1, 4
    ball = bpy_mod.data.objects["Ball"]
    for f, x in ((1, -1.5), (4, 1.0)):
        ball.location.x = x
        ball.keyframe_insert("location", index=0, frame=f)
    drv = ball.driver_add("sdf.params_sphere.radius").driver
    drv.type, drv.expression = "SCRIPTED", "0.5 + frame * 0.125"       # a simple expression: no Python needed
    save_blend(tmp_path / "anim.blend")
    from addon.blender.animation import fcurves
    (fc,) = [c for c in fcurves(ball) if c.data_path == "location"]
    assert fc.keyframe_points[0].interpolation == "BEZIER"
    xs = {f: float(np.float32(fc.evaluate(f))) for f in range(1, 5)}
    assert len(set(xs.values())) == 4 and xs[2] - xs[1] < xs[3] - xs[2], "eased: Bezier, not linear"

    code, _, err = run_main("render", "--preset", tmp_path / "anim.blend", "--frames", "1-4",
                            "--out", tmp_path / "b" / "frame_####.exr")
    assert code == 0, err
    for f in range(1, 5):
        still = _static(raw, tmp_path / f"still_{f}.json", {
            ("objects", 1, "location"): [xs[f], 0, 1], ("objects", 1, "params", "radius"): 0.5 + f * 0.125})
        code, _, err = run_main("render", "--preset", still, "--out", tmp_path / f"still_{f}.exr")
        assert code == 0, err
        _same_image(tmp_path / "b" / f"frame_{f:04d}.exr", tmp_path / f"still_{f}.exr")


def test_the_preview_follows_playback_and_drops_frames_rather_than_fall_behind(bpy_mod, fresh):
    """Two seconds of playback at 24 fps (frame_set every 1/24 s runs frame_change_post, as the
    timeline does) with frames that take 0.1 s: one frame in flight at a time (the stand-in worker
    asserts it), every image shown is the pose of a frame that was current when it was captured,
    at most two frame times and a tick behind the timeline, about one image per frame time (the
    rest dropped), the last frame shown soon after playback stops, and each capture re-read only
    the object that animates."""
    from addon.blender import preview
    from addon.blender.animation import fcurves
    bpy_mod.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "primitives.json"))
    scene = bpy_mod.context.scene
    scene.render.resolution_x, scene.render.resolution_y = 32, 18
    sphere = bpy_mod.data.objects["Sphere"]
    for f, x in ((1, 0.0), (49, 4.8)):
        sphere.location.x = x
        sphere.keyframe_insert("location", index=0, frame=f)
    for fc in fcurves(sphere):
        for kp in fc.keyframe_points:
            kp.interpolation = "LINEAR"
    scene.frame_set(1)
    clock, frame_time, tick, fps = Clock(), 0.1, preview.TIMER_S, 24.0
    live = preview.LivePreview(worker_factory=lambda: StandInWorker(clock, frame_time), clock=clock)
    shown = []
    real_show = preview.show_pixels

    def record(rgba, width, height, stats=None):
        real_show(rgba, width, height, stats)
        shown.append((clock.t, float(rgba[0, 0, 0]), scene.frame_current))
    preview.show_pixels, saved, preview.live = record, preview.live, live
    try:
        live.start()
        frame, next_frame_at = 1, 0.0
        while clock.t < 2.5:
            if frame < 49 and clock.t >= next_frame_at - 1e-9:
                frame += 1
                scene.frame_set(frame)                # runs frame_change_post -> on_frame_change
                next_frame_at += 1.0 / fps
            live.tick()
            clock.t = round(clock.t + tick, 6)
        stopped_at = 48 / fps
        assert frame == 49
        playing = [s for s in shown if s[0] <= stopped_at]
        assert int(stopped_at / frame_time) - 2 <= len(playing) <= int(stopped_at / frame_time) + 1, \
            f"{len(playing)} images in {stopped_at:.2f} s of playback: one per frame time"
        assert len(playing) < 48 / 2, "frames were dropped"
        for t, x, current in playing:
            f_shown = round(x / 0.1) + 1                     # x = 0.1 (f - 1)
            assert abs(x - 0.1 * (f_shown - 1)) < 1e-5, "an image is the pose of one frame"
            behind = current - f_shown
            assert 0 <= behind <= (2 * frame_time + tick) * fps + 1, f"{behind} frames behind at {t:.2f} s"
        final = next(s for s in shown if abs(s[1] - 4.8) < 1e-5)
        assert final[0] - stopped_at <= 2 * frame_time + tick + 1e-6
        assert live.reader.last_read == 1, "a frame change re-reads the object that animates, not the scene"
    finally:
        preview.show_pixels = real_show
        preview.live = saved
        live.stop()


def test_render_frames_operator_writes_the_range_and_leaves_the_scene_as_it_was(bpy_mod, fresh, tmp_path):
    from addon.blender.build import build_scene
    from addon.core import preset
    scene = bpy_mod.context.scene
    build_scene(preset.load(ANIMATED), scene)
    scene.frame_set(3)
    ball = bpy_mod.data.objects["Ball"]
    before = tuple(ball.location)
    assert bpy_mod.ops.sdf.render_frames(filepath=str(tmp_path / "op" / "f_####.exr"), frames="2-6:2",
                                         method="skipping", spp=1) == {"FINISHED"}
    assert sorted(p.name for p in (tmp_path / "op").iterdir()) == [
        "f_0002.exr", "f_0002.json", "f_0004.exr", "f_0004.json", "f_0006.exr", "f_0006.json"]
    assert scene.frame_current == 3 and tuple(ball.location) == before, "the scene's frame and pose are back"
    code, _, err = run_main("render", "--preset", ANIMATED, "--frames", "4", "--out", tmp_path / "cli_####.exr")
    assert code == 0, err
    _same_image(tmp_path / "op" / "f_0004.exr", tmp_path / "cli_0004.exr")
    # the scene's own range when none is given; frames that exist are skipped
    from addon.blender.headless import fresh_scene
    build_scene(preset.load(ANIMATED), fresh_scene())
    kept = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "op").iterdir()}
    assert bpy_mod.ops.sdf.render_frames(filepath=str(tmp_path / "op" / "f_####.exr")) == {"FINISHED"}
    assert len(list((tmp_path / "op").glob("f_*.exr"))) == 6
    assert {n: (tmp_path / "op" / n).stat().st_mtime_ns for n in kept} == kept, "frames that existed are untouched"


@pytest.mark.parametrize("kw, fragment", [
    ({"filepath": "{d}/f.exr"}, "no #### for the frame number"),
    ({"filepath": "{d}/f_####.jpg"}, "unsupported format"),
    ({"filepath": "{d}/f_####.exr", "frames": "9-1"}, "ends before it starts"),
    ({"filepath": "{d}/f_####.exr", "method": "marching"}, "is not one of"),
    ({"filepath": "{d}/f_####.exr", "spp": 3}, "spp 3"),
])
def test_render_frames_operator_reports_bad_input_and_writes_nothing(bpy_mod, fresh, tmp_path, kw, fragment):
    from addon.blender.build import build_scene
    from addon.core import preset
    build_scene(preset.load(ANIMATED), bpy_mod.context.scene)
    kw = {k: v.format(d=tmp_path / "out") if isinstance(v, str) else v for k, v in kw.items()}
    with pytest.raises(RuntimeError, match=fragment):
        bpy_mod.ops.sdf.render_frames(**kw)
    assert not (tmp_path / "out").exists(), "nothing written, not even the folder"


def test_the_interfaces_range_renders_frame_by_frame_on_the_gl_thread_and_stops_on_esc(bpy_mod, fresh, tmp_path):
    """What the operator's timer does in the interface (render_frames.FrameRangeTask): each frame posed on
    the main thread, rendered and written on the GL thread, the same files as the background path;
    Esc (stop) ends the range after the frame in hand; the scene's frame is put back."""
    import time

    from addon.blender import glthread, preview, render_frames
    from addon.blender.build import build_scene
    from addon.core import preset
    scene = bpy_mod.context.scene
    build_scene(preset.load(ANIMATED), scene)
    scene.frame_set(2)
    assert bpy_mod.ops.sdf.render_frames(filepath=str(tmp_path / "bg" / "f_####.exr"), frames="1-6") == {"FINISHED"}

    def drive(run, stop_after=None):
        threads = set()
        deadline = time.monotonic() + 120
        while True:
            if run.task is not None and run.task.done.is_set():
                threads.add(run.task.thread)
            if stop_after is not None and len(run.done) >= stop_after:
                run.stop()
            if run.step():
                return threads
            assert time.monotonic() < deadline
            time.sleep(0.002)

    run = render_frames.FrameRangeTask(render_frames.FrameRange(scene, str(tmp_path / "ui" / "f_####.exr"), "1-6"),
                                       preview.gl_worker())
    assert drive(run) == {glthread.Worker.THREAD_NAME}
    assert run.done == [1, 2, 3, 4, 5, 6] and run.error is None and run.summary() == "Rendered 6 frames (1-6)"
    for f in range(1, 7):
        _same_image(tmp_path / "ui" / f"f_{f:04d}.exr", tmp_path / "bg" / f"f_{f:04d}.exr")
    assert scene.frame_current == 2

    stopped = render_frames.FrameRangeTask(render_frames.FrameRange(scene, str(tmp_path / "esc" / "f_####.exr"),
                                                                    "1-6"), preview.gl_worker())
    drive(stopped, stop_after=1)
    written = sorted(p.name for p in (tmp_path / "esc").glob("*.exr"))
    assert written == [f"f_{f:04d}.exr" for f in stopped.done] and 1 <= len(written) <= 2
    assert stopped.summary().endswith(f"stopped with {6 - len(written)} left")
    assert scene.frame_current == 2


def test_saving_an_animated_scene_keeps_its_keys_and_says_what_a_preset_cannot_hold(bpy_mod, fresh, tmp_path):
    """sdf.save_preset writes the F-curves back as a preset's keys: the animated fixture comes back
    equal, keys and all; a scene keyed in Blender (Bezier, one axis) comes back as the same curve;
    a driver is reported as not saved."""
    from addon.blender.animation import fcurves
    from addon.blender.build import build_scene
    from addon.blender.headless import fresh_scene
    from addon.core import preset
    original = preset.load(ANIMATED)
    build_scene(original, bpy_mod.context.scene)
    assert bpy_mod.ops.sdf.save_preset(filepath=str(tmp_path / "saved.json")) == {"FINISHED"}
    assert preset.load(tmp_path / "saved.json") == original

    scene = fresh_scene()
    build_scene(preset.load("primitives"), scene)
    sphere = bpy_mod.data.objects["Sphere"]
    for f, x in ((1, 0.0), (10, 2.0), (20, -1.0)):
        sphere.location.x = x
        sphere.keyframe_insert("location", index=0, frame=f)
    sphere.driver_add("sdf.params_sphere.radius").driver.expression = "1 + frame * 0.01"
    bpy_mod.ops.sdf.save_preset(filepath=str(tmp_path / "keyed.json"))
    saved = json.loads((tmp_path / "keyed.json").read_text())
    entry = next(o for o in saved["objects"] if o["name"] == "Sphere")
    assert [k[0] for k in entry["animation"]["location"]["keys"]] == [1, 10, 20]
    assert "interpolation" not in entry["animation"]["location"], "Bezier: the preset's default"
    assert "params.radius" not in entry["animation"]
    (orig_fc,) = [fc for fc in fcurves(sphere) if fc.data_path == "location"]
    want = [orig_fc.evaluate(t) for t in np.arange(0, 22, 0.5)]
    # the same curve when the preset is built again
    again = fresh_scene()
    build_scene(preset.load(tmp_path / "keyed.json"), again)
    fx = next(fc for fc in fcurves(bpy_mod.data.objects["Sphere"]) if fc.data_path == "location" and fc.array_index == 0)
    assert [fx.evaluate(t) for t in np.arange(0, 22, 0.5)] == pytest.approx(want, abs=1e-6)
    # what was not saved is said
    from addon.blender.animation import read_animation
    from addon.blender.extract import read_scene
    scene = fresh_scene()
    build_scene(preset.load("primitives"), scene)
    s = bpy_mod.data.objects["Sphere"]
    s.driver_add("sdf.params_sphere.radius").driver.expression = "1 + frame * 0.01"
    _, notes = read_animation(scene, read_scene(scene))
    assert notes == ["Sphere: the driver on sdf.params_sphere.radius is not saved (a preset holds keys, not drivers)"]


def test_a_range_rendering_in_the_interface_does_not_feed_its_frames_to_the_live_preview(bpy_mod, fresh, tmp_path):
    """With the live preview on, the range's own frame changes are not preview edits (they would
    double the GL work); the frame put back at the end is one."""
    import time

    from addon.blender import glthread, preview, render_frames
    from addon.blender.build import build_scene
    from addon.core import preset
    scene = bpy_mod.context.scene
    build_scene(preset.load(ANIMATED), scene)
    clock = Clock()
    live = preview.LivePreview(worker_factory=lambda: StandInWorker(clock), clock=clock)
    saved, preview.live = preview.live, live
    gl = glthread.Worker()
    try:
        live.start()
        scene.frame_set(2)
        before = live.loop.serial
        run = render_frames.FrameRangeTask(render_frames.FrameRange(scene, str(tmp_path / "f_####.exr"), "3-6"), gl)
        deadline = time.monotonic() + 120
        while not run.step():
            assert live.loop.serial == before, "a frame of the range reached the preview"
            assert time.monotonic() < deadline
            time.sleep(0.002)
        assert run.done == [3, 4, 5, 6]
        assert live.loop.serial == before + 1 and scene.frame_current == 2, "the frame put back is shown"
        scene.frame_set(4)
        assert live.loop.serial == before + 2, "and playback is followed again"
    finally:
        preview.live = saved
        live.stop()
        gl.stop()


@pytest.mark.parametrize("pattern", ["frame_####", "f_##", "f_#", "a##_b###"])
def test_frame_names_are_blenders_own(bpy_mod, fresh, pattern):
    from addon.core.frame_range import frame_path
    r = bpy_mod.context.scene.render
    r.image_settings.file_format = "PNG"
    r.filepath = "//" + pattern
    for f in (-123, -7, 0, 5, 12345):
        assert frame_path(pattern + ".png", f).name == bpy_mod.path.basename(r.frame_path(frame=f)), f


def test_a_blend_with_a_python_driver_renders_its_pose_and_a_broken_driver_is_one_line(bpy_mod, fresh, tmp_path, cli):
    """A driver with a Python expression (not one of Blender's simple expressions) on an SDF
    parameter, rendered by a fresh process (as a farm does): the add-on is registered before the
    .blend loads, so the driver evaluates as the file loads and at every frame; a driver that
    cannot be evaluated stops the render."""
    from addon.blender.build import build_scene
    from addon.blender.headless import fresh_scene, save_blend
    from addon.core import preset
    raw = json.loads(ANIMATED.read_text())
    base = _static(raw, tmp_path / "base.json", {})
    build_scene(preset.load(base), bpy_mod.context.scene)
    drv = bpy_mod.data.objects["Ball"].driver_add("sdf.params_sphere.radius").driver
    drv.expression = "max([0.5, 0.25]) + frame * 0.125"
    assert not drv.is_simple_expression
    save_blend(tmp_path / "py.blend")
    r = cli("render", "--preset", tmp_path / "py.blend", "--frames", "2-3", "--out", tmp_path / "p_####.exr")
    assert r.returncode == 0, r.stderr
    for f in (2, 3):
        still = _static(raw, tmp_path / f"still_{f}.json", {("objects", 1, "params", "radius"): 0.5 + f * 0.125})
        assert run_main("render", "--preset", still, "--out", tmp_path / f"still_{f}.exr")[0] == 0
        _same_image(tmp_path / f"p_{f:04d}.exr", tmp_path / f"still_{f}.exr")

    build_scene(preset.load(base), fresh_scene())
    drv = bpy_mod.data.objects["Ball"].driver_add("sdf.params_sphere.radius").driver
    drv.expression = "no_such_name * 2"
    save_blend(tmp_path / "broken.blend")
    r = cli("render", "--preset", tmp_path / "broken.blend", "--frames", "1-2", "--out", tmp_path / "b_####.exr")
    ours = r.stderr.strip().splitlines()[-1]           # (above it, Blender's own report of the driver)
    assert r.returncode == 2 and ours.startswith(f"error: {tmp_path / 'broken.blend'}: the driver on 'Ball' "
                                                 "sdf.params_sphere.radius[0] cannot be evaluated"), r.stderr
    assert not list(tmp_path.glob("b_*")), "nothing written"

    # Python that Blender runs only for a trusted file: an error, unless --enable-autoexec (-y)
    build_scene(preset.load(base), fresh_scene())
    drv = bpy_mod.data.objects["Ball"].driver_add("sdf.params_sphere.radius").driver
    drv.expression = "__import__('math').sqrt(frame) * 0.5"
    save_blend(tmp_path / "trusted.blend")
    r = cli("render", "--preset", tmp_path / "trusted.blend", "--frames", "4", "--out", tmp_path / "t_####.exr")
    assert r.returncode == 2 and "--enable-autoexec" in r.stderr.strip().splitlines()[-1], r.stderr
    r = cli("render", "--preset", tmp_path / "trusted.blend", "--frames", "4", "--enable-autoexec",
            "--out", tmp_path / "t_####.exr")
    assert r.returncode == 0, r.stderr
    still = _static(raw, tmp_path / "still_t.json", {("objects", 1, "params", "radius"): 1.0})
    assert run_main("render", "--preset", still, "--out", tmp_path / "still_t.exr")[0] == 0
    _same_image(tmp_path / "t_0004.exr", tmp_path / "still_t.exr")


def test_saving_says_what_moves_an_object_besides_its_own_channels(bpy_mod, fresh):
    """Keys a preset cannot hold are named, not dropped silently: a quaternion rotation, an animated
    parent the object is not read relative to (a plain empty with a parent inverse), a constraint."""
    from addon.blender.animation import read_animation
    from addon.blender.build import build_scene
    from addon.blender.extract import read_scene
    from addon.core import preset
    scene = bpy_mod.context.scene
    build_scene(preset.load("primitives"), scene)
    box = next(o for o in scene.objects if o.name.startswith("Box"))
    box.rotation_mode = "QUATERNION"
    box.keyframe_insert("rotation_quaternion", frame=1)
    rig = bpy_mod.data.objects.new("Rig", None)
    scene.collection.objects.link(rig)
    rig.keyframe_insert("location", frame=1)
    sphere = bpy_mod.data.objects["Sphere"]
    sphere.parent = rig
    sphere.matrix_parent_inverse = rig.matrix_world.inverted() @ __import__("mathutils").Matrix.Translation((0, 0, 1))
    torus = next(o for o in scene.objects if o.name.startswith("Torus"))
    torus.constraints.new("COPY_LOCATION").target = rig
    tracks, notes = read_animation(scene, read_scene(scene))
    assert tracks == ()
    text = " | ".join(notes)
    assert f"{box.name}: the keys on rotation_quaternion are not saved" in text
    assert "Sphere: moves with the animated parent 'Rig'" in text
    assert f"{torus.name}: constraints are not saved" in text


def test_the_render_frames_dialog_offers_the_methods_as_a_list(bpy_mod, fresh, tmp_path):
    """Issue 25, item 6: the dialog's method was free text; it is a choice of the panel's method or
    one of the methods, while scripts and the farm still pass `method` by name."""
    from addon.blender.build import build_scene
    from addon.core import preset
    from addon.gpu import methods
    build_scene(preset.load(ANIMATED), bpy_mod.context.scene)
    rna = bpy_mod.ops.sdf.render_frames.get_rna_type().properties["method_choice"]
    assert rna.type == "ENUM"
    from addon.blender.operators import _method_choices
    ids = [i[0] for i in _method_choices()]
    from addon.gpu.settings import METHODS
    assert ids[0] == "PANEL" and set(METHODS) <= set(ids) and set(ids) - {"PANEL"} <= set(methods.available())
    out = tmp_path / "c" / "f_####.json"
    assert bpy_mod.ops.sdf.render_frames(filepath=str(tmp_path / "c" / "f_####.exr"), frames="2",
                                         method_choice="sphere", spp=1) == {"FINISHED"}
    import json
    assert json.loads((tmp_path / "c" / "f_0002.json").read_text())["method"] == "sphere"
