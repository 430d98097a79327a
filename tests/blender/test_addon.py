"""The add-on through bpy in background mode: every operator, the Add menu, extraction of lights
and cameras, operand order, and the refresh behaviour (a value or transform change never
compiles; a change of structure compiles once)."""
import json
import re
from pathlib import Path

import numpy as np
import pytest

from addon.core import catalog, preset

ROOT = Path(__file__).resolve().parents[2]


def _small(bpy, w=48, h=27):
    s = bpy.context.scene
    s.render.resolution_x, s.render.resolution_y, s.render.resolution_percentage = w, h, 100


def _stats(bpy):
    return json.loads(bpy.data.images["SDF Preview"]["sdf_stats"])


class _Recorder:
    """Stands in for a UILayout (headless Blender draws no menus): records what draw() asks for."""

    def __init__(self):
        self.calls = []

    def operator(self, idname, text="", **kw):
        props = type("Props", (), {})()
        self.calls.append(("operator", idname, text, props))
        return props

    def menu(self, idname, text="", **kw):
        self.calls.append(("menu", idname, text, None))

    def separator(self, **kw):
        self.calls.append(("separator", None, None, None))


def test_add_menu_lists_every_kind(bpy_mod, fresh):
    """Shift+A > SDF: the real draw functions of the menus, hooked into Blender's Add menu,
    list every kind of the catalog once, each adding its own kind."""
    from addon.blender import ui
    assert ui.draw_add_menu in bpy_mod.types.VIEW3D_MT_add.draw._draw_funcs
    top = _Recorder()
    ui.draw_add_menu(type("M", (), {"layout": top})(), bpy_mod.context)
    assert ("menu", "VIEW3D_MT_sdf_add") in [c[:2] for c in top.calls]
    sub = _Recorder()
    bpy_mod.types.VIEW3D_MT_sdf_add.draw(type("M", (), {"layout": sub})(), bpy_mod.context)
    menus = [c[1] for c in sub.calls if c[0] == "menu"]
    assert menus == [m.bl_idname for m in ui.CATEGORY_MENUS]
    added = []
    for idname in menus:
        assert hasattr(bpy_mod.types, idname)
        rec = _Recorder()
        getattr(bpy_mod.types, idname).draw(type("M", (), {"layout": rec})(), bpy_mod.context)
        for kind, idn, text, props in rec.calls:
            assert idn == "sdf.add_primitive" and text
            added.append(props.kind)
    assert sorted(added) == sorted(catalog.names())


@pytest.mark.parametrize("kind", catalog.names())
def test_add_primitive_for_every_kind(bpy_mod, fresh, kind):
    bpy_mod.context.scene.cursor.location = (1.0, 2.0, 3.0)
    assert bpy_mod.ops.sdf.add_primitive(kind=kind) == {"FINISHED"}
    obj = bpy_mod.context.active_object
    assert obj.type == "EMPTY" and obj.sdf.kind == kind
    assert tuple(obj.location) == pytest.approx((1.0, 2.0, 3.0))
    assert obj.empty_display_type == catalog.get(kind).display[0]
    spec = catalog.get(kind)
    from addon.blender.build import display_for       # (a sampled kind without OpenVDB: size 1)
    expected_size = display_for(kind, spec.validate_params({}, kind))[1]
    assert obj.empty_display_size == pytest.approx(max(expected_size, 1e-3), rel=1e-6)


def test_add_into_the_selected_operator_keeps_order(bpy_mod, fresh):
    bpy_mod.ops.sdf.add_primitive(kind="subtraction")
    op = bpy_mod.context.active_object
    bpy_mod.ops.sdf.add_primitive(kind="box")
    base = bpy_mod.context.active_object
    op.select_set(True)
    bpy_mod.context.view_layer.objects.active = op
    bpy_mod.ops.sdf.add_primitive(kind="sphere")
    hole = bpy_mod.context.active_object
    assert base.parent == op and hole.parent == op
    assert (base.sdf.order, hole.sdf.order) == (0, 1)
    from addon.blender.extract import read_scene
    (node,) = read_scene(bpy_mod.context.scene).objects
    assert [c.kind for c in node.children] == ["box", "sphere"]
    # reorder: the sphere becomes the base of the cut
    assert bpy_mod.ops.sdf.move_operand(direction="UP", name=hole.name) == {"FINISHED"}
    (node,) = read_scene(bpy_mod.context.scene).objects
    assert [c.kind for c in node.children] == ["sphere", "box"]
    with pytest.raises(RuntimeError, match="must be an operand of an SDF operator"):
        bpy_mod.ops.sdf.move_operand(direction="UP", name=op.name)


def test_property_ranges_refuse_invalid_values(bpy_mod, fresh):
    bpy_mod.ops.sdf.add_primitive(kind="sphere")
    obj = bpy_mod.context.active_object
    obj.sdf.params_sphere.radius = -5.0
    assert obj.sdf.params_sphere.radius == 0.0          # clamped to the catalog's minimum
    obj.sdf.params_sphere.radius = 1e9
    assert obj.sdf.params_sphere.radius == catalog.get("sphere").param("radius").max


@pytest.mark.parametrize("ltype", ["SUN", "POINT", "SPOT", "AREA"])
def test_extraction_of_each_light_type(bpy_mod, fresh, ltype):
    from addon.blender.extract import read_scene
    light = bpy_mod.data.lights.new("L", ltype)
    light.energy, light.color, light.use_shadow = 123.0, (0.5, 0.25, 1.0), ltype != "AREA"
    if ltype == "SUN":
        light.angle = 0.2
    elif ltype in ("POINT", "SPOT"):
        light.shadow_soft_size = 0.3
        if ltype == "SPOT":
            light.spot_size, light.spot_blend = 0.8, 0.4
    else:
        light.shape, light.size, light.size_y = "RECTANGLE", 2.0, 0.5
    obj = bpy_mod.data.objects.new("L", light)
    bpy_mod.context.scene.collection.objects.link(obj)
    obj.location, obj.rotation_euler = (1, 2, 3), (0.1, 0.2, 0.3)
    (li,) = read_scene(bpy_mod.context.scene).lights
    assert li.type == ltype and li.energy == pytest.approx(123.0) and li.color == pytest.approx((0.5, 0.25, 1.0))
    assert li.location == pytest.approx((1, 2, 3)) and li.rotation_euler == pytest.approx((0.1, 0.2, 0.3))
    assert li.cast_shadows == (ltype != "AREA")
    if ltype == "SUN":
        assert li.angle == pytest.approx(0.2)
    elif ltype in ("POINT", "SPOT"):
        assert li.radius == pytest.approx(0.3)
    if ltype == "SPOT":
        assert (li.spot_size, li.spot_blend) == pytest.approx((0.8, 0.4))
    if ltype == "AREA":
        assert (li.shape, li.size, li.size_y) == ("RECTANGLE", pytest.approx(2.0), pytest.approx(0.5))


@pytest.mark.parametrize("ctype", ["PERSP", "ORTHO"])
def test_extraction_of_both_camera_types_and_world(bpy_mod, fresh, ctype):
    from addon.blender.extract import read_scene
    cam = bpy_mod.data.cameras.new("C")
    cam.type, cam.lens, cam.ortho_scale, cam.sensor_fit = ctype, 35.0, 7.0, "VERTICAL"
    cam.shift_x, cam.clip_start, cam.clip_end = 0.1, 0.5, 50.0
    obj = bpy_mod.data.objects.new("C", cam)
    bpy_mod.context.scene.collection.objects.link(obj)
    bpy_mod.context.scene.camera = obj
    obj.location = (0, -5, 1)
    world = bpy_mod.data.worlds.new("W")
    bpy_mod.context.scene.world = world
    from addon.blender.build import ensure_world_nodes
    ensure_world_nodes(world).inputs["Color"].default_value = (0.1, 0.2, 0.3, 1.0)
    ensure_world_nodes(world).inputs["Strength"].default_value = 2.0
    model = read_scene(bpy_mod.context.scene)
    c = model.camera
    assert c.type == ctype and c.lens == pytest.approx(35.0) and c.ortho_scale == pytest.approx(7.0)
    assert c.sensor_fit == "VERTICAL" and c.shift_x == pytest.approx(0.1)
    assert (c.clip_start, c.clip_end) == pytest.approx((0.5, 50.0)) and c.location == pytest.approx((0, -5, 1))
    assert model.world.color == pytest.approx((0.1, 0.2, 0.3)) and model.world.strength == pytest.approx(2.0)


def test_preview_toggle_refresh_and_compile_behaviour(bpy_mod, fresh):
    assert bpy_mod.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "primitives.json")) == {"FINISHED"}
    _small(bpy_mod)
    assert bpy_mod.ops.sdf.preview_toggle() == {"FINISHED"}
    img = bpy_mod.data.images["SDF Preview"]
    assert tuple(img.size) == (48, 27) and img.colorspace_settings.name == "Linear Rec.709"
    first = _stats(bpy_mod)
    assert first["method"] == "skipping" and first["width"] == 48
    pixels = np.empty(48 * 27 * 4, np.float32)
    img.pixels.foreach_get(pixels)
    assert pixels.reshape(27, 48, 4)[..., :3].std() > 0.01
    # a transform and a value change: no compile
    bpy_mod.data.objects["Sphere"].location.x += 0.7
    bpy_mod.data.objects["Sphere"].sdf.params_sphere.radius = 0.8
    bpy_mod.ops.sdf.preview_refresh()
    second = _stats(bpy_mod)
    assert second["program_compiles"] == first["program_compiles"]
    # a structure change: compiles once; the same structure again: from the cache
    bpy_mod.ops.sdf.add_primitive(kind="torus")
    bpy_mod.ops.sdf.preview_refresh()
    third = _stats(bpy_mod)
    bpy_mod.ops.sdf.preview_refresh()
    assert _stats(bpy_mod)["program_compiles"] == third["program_compiles"]
    assert third["program_compiles"] > second["program_compiles"]
    assert third["program_compiles"] - second["program_compiles"] <= 2      # pre-pass and full pass
    # the settings in the panel drive the render
    bpy_mod.context.scene.sdf_preview.method = "sphere"
    bpy_mod.ops.sdf.preview_refresh()
    assert _stats(bpy_mod)["method"] == "sphere"
    from addon.blender import preview
    assert preview.is_live()
    assert bpy_mod.ops.sdf.preview_toggle() == {"FINISHED"}
    assert not preview.is_live()
    assert "live" not in bpy_mod.context.scene.sdf_preview.bl_rna.properties, "the preview's state is not saved"


def test_panel_settings_drive_the_render(bpy_mod, fresh):
    """Low-res factor, head-start mode, scale factor, early epsilon, culling, bounds, samples, shadows,
    AO, fog."""
    bpy_mod.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "primitives.json"))
    _small(bpy_mod, 32, 18)
    p = bpy_mod.context.scene.sdf_preview
    bpy_mod.ops.sdf.preview_refresh()
    base = _stats(bpy_mod)
    assert base["spp"] == 1 and base["steps"]["shadow"] > 0
    p.lowres_factor, p.head_start_mode, p.scale_factor, p.early_eps = 8, "paper", 1.02, 0.1
    p.spp, p.shadows, p.ambient_occlusion, p.fog_density = "4", False, True, 0.05
    p.cull, p.bounds = True, True
    bpy_mod.ops.sdf.preview_refresh()
    st = _stats(bpy_mod)
    ts = st["settings"]
    assert (ts["lowres_factor"], ts["head_start"]) == (8, "paper")
    assert ts["cull"] is True and ts["bounds"] is True
    assert ts["scale_factor"] == pytest.approx(1.02) and ts["early_eps"] == pytest.approx(0.1)
    assert st["spp"] == 4 and st["steps"]["shadow"] == 0
    from addon.blender.extract import read_scene
    model = read_scene(bpy_mod.context.scene, view=True)
    assert model.render.ambient_occlusion and model.render.fog_density == pytest.approx(0.05)
    assert st["topology"] != base["topology"]          # AO and fog are compiled in, shadows out


def test_no_camera_uses_the_viewport_view(bpy_mod, fresh):
    """Without a scene camera the 3D viewport's view is the camera (its view matrix, inverted)."""
    from addon.blender.extract import SceneReader
    from addon.core.camera import camera_frame
    bpy_mod.context.scene.camera = None
    view = np.eye(4)
    view[:3, 3] = (0.0, 0.0, -10.0)                     # the viewport 10 m back along +Z, looking down
    model = SceneReader().read(bpy_mod.context.scene, view_matrix=view.tolist())
    frame = np.asarray(camera_frame(model.camera), dtype=np.float64)
    assert np.allclose(frame[:3, 3], (0.0, 0.0, 10.0))
    assert np.allclose(frame[:3, 2], (0.0, 0.0, 1.0))    # looking down its local -Z, onto the origin


class _Layout:
    """Any UILayout call: records labels and properties, returns itself for rows, columns, boxes."""

    def __init__(self, log=None):
        self.log = [] if log is None else log

    def label(self, text="", **kw):
        self.log.append(("label", text))

    def prop(self, data, name, **kw):
        self.log.append(("prop", name))

    def operator(self, idname, **kw):
        self.log.append(("operator", idname))
        return type("Props", (), {})()

    def __getattr__(self, name):                 # row(), column(), box(), separator(), ...
        return lambda *a, **kw: _Layout(self.log)

    def __setattr__(self, name, value):          # use_property_split, alert, ...
        if name == "log":
            object.__setattr__(self, name, value)


def test_n_panel_shows_the_last_frame_and_the_error(bpy_mod, fresh):
    """The N-panel's real draw function: settings, the last frame's time, evaluations per pixel,
    method and compile count; a compile error as file:line."""
    from addon.blender import preview, ui
    assert preview.on_depsgraph_update in bpy_mod.app.handlers.depsgraph_update_post
    bpy_mod.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "primitives.json"))
    _small(bpy_mod, 32, 18)
    bpy_mod.ops.sdf.preview_refresh()
    st = _stats(bpy_mod)
    layout = _Layout()
    ui.VIEW3D_PT_sdf_preview.draw(type("P", (), {"layout": layout})(), bpy_mod.context)
    labels = [t for kind, t in layout.log if kind == "label"]
    props = {t for kind, t in layout.log if kind == "prop"}
    assert {"spp", "render_spp", "shadows", "ambient_occlusion", "resolution_percentage"} <= props
    assert "method" not in props                  # the tracer's knobs: the collapsed Advanced sub-panel
    sub = _Layout()
    ui.VIEW3D_PT_sdf_preview_advanced.draw(type("P", (), {"layout": sub})(), bpy_mod.context)
    assert {"method", "lowres_factor", "cull"} <= {t for kind, t in sub.log if kind == "prop"}
    assert f"{st['method']} 32x18, 1 spp" in labels
    assert f"{st['frame_ms']:.1f} ms, {st['steps_per_pixel']:.1f} evaluations/px" in labels
    assert f"programs compiled: {st['program_compiles']}" in labels
    message = ("generated/map.glsl:12: 'undefined_name' : undeclared identifier, and a second clause long "
               "enough to need wrapping")
    bpy_mod.context.scene.sdf_preview.last_error = message
    layout = _Layout()
    ui.VIEW3D_PT_sdf_preview.draw(type("P", (), {"layout": layout})(), bpy_mod.context)
    labels = [t for kind, t in layout.log if kind == "label"]
    start = next(i for i, t in enumerate(labels) if t.startswith("generated/map.glsl:12:"))
    lines = labels[start:start + len(ui.wrapped_lines(message, 260))]
    assert len(lines) > 1 and " ".join(lines) == message, "the whole error, wrapped to the panel"
    assert max(len(t) for t in lines) <= 260 // 7
    bpy_mod.context.scene.sdf_preview.last_error = ""


def test_preview_resolution_percentage(bpy_mod, fresh):
    bpy_mod.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "sponza.json"))
    _small(bpy_mod, 64, 36)
    bpy_mod.context.scene.sdf_preview.resolution_percentage = 50
    bpy_mod.ops.sdf.preview_refresh()
    assert tuple(bpy_mod.data.images["SDF Preview"].size) == (32, 18)


def _break_the_shader(monkeypatch):
    """The next frame compiles a map() with an undeclared name (a new topology, no cache hit)."""
    from addon.blender import glthread, preview
    from addon.core import codegen
    glthread.renderer().forget_scene()       # generate the code again even where the structure is the same
    real = codegen.generate

    def broken(scene, **kw):
        g = real(scene, **kw)
        g.functions["map"] = g.functions["map"].replace("return", "return undefined_name +", 1)
        g.topology += "-broken"
        return g
    monkeypatch.setattr(codegen, "generate", broken)


def test_failed_shader_reports_file_line_and_keeps_the_last_preview(bpy_mod, fresh, monkeypatch):
    bpy_mod.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "primitives.json"))
    _small(bpy_mod)
    bpy_mod.ops.sdf.preview_refresh()
    good = _stats(bpy_mod)
    _break_the_shader(monkeypatch)
    with pytest.raises(RuntimeError, match="generated/map.glsl:"):
        bpy_mod.ops.sdf.preview_refresh()
    err = bpy_mod.context.scene.sdf_preview.last_error
    assert err.startswith("generated/map.glsl:") and "undefined_name" in err
    assert _stats(bpy_mod) == good, "the last good preview stays"


def test_save_and_load_preset_operators(bpy_mod, fresh, tmp_path):
    bpy_mod.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "columns.json"))
    out = tmp_path / "saved.json"
    assert bpy_mod.ops.sdf.save_preset(filepath=str(out)) == {"FINISHED"}
    assert preset.to_dict(preset.load(out)) == preset.to_dict(preset.load("columns"))


def test_bad_preset_is_reported_and_leaves_the_scene_untouched(bpy_mod, fresh, tmp_path):
    bpy_mod.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "primitives.json"))
    before = sorted(o.name for o in bpy_mod.data.objects)
    bad = ROOT / "tests" / "fixtures" / "bad_presets" / "unknown_kind.json"
    with pytest.raises(RuntimeError, match="unknown kind 'blob'"):
        bpy_mod.ops.sdf.load_preset(filepath=str(bad))
    assert sorted(o.name for o in bpy_mod.data.objects) == before


def test_export_render_with_comparison(bpy_mod, fresh, tmp_path):
    bpy_mod.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "sponza.json"))
    _small(bpy_mod, 64, 36)
    target = tmp_path / "frame.exr"
    assert bpy_mod.ops.sdf.export_render(filepath=str(target), compare=True) == {"FINISHED"}
    for name in ("frame.exr", "frame_sphere.exr", "frame_flip.png", "frame_metrics.json"):
        assert (tmp_path / name).is_file(), name
    m = json.loads((tmp_path / "frame_metrics.json").read_text())
    assert m["method"] == "skipping" and m["psnr"] > 20 and 0 <= m["flip"] < 0.5
    from addon.core.imagefile import read_image
    assert set(read_image(target)) >= {"rgb", "alpha", "Z", "steps"}
    with pytest.raises(RuntimeError, match="unsupported format"):
        bpy_mod.ops.sdf.export_render(filepath=str(tmp_path / "frame.jpg"))
    # PNG: display-encoded (sRGB) 8-bit, the same picture as the EXR's linear one
    png = tmp_path / "frame.png"
    assert bpy_mod.ops.sdf.export_render(filepath=str(png)) == {"FINISHED"}
    import OpenImageIO as oiio
    inp = oiio.ImageInput.open(str(png))
    spec = inp.spec()
    pixels = inp.read_image(format="uint8")
    inp.close()
    assert (spec.width, spec.height) == (64, 36) and spec.format == oiio.UINT8
    lin = read_image(target)["rgb"][::-1]                 # bottom row first -> top row first
    srgb = np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * np.clip(lin, 0, None) ** (1 / 2.4) - 0.055)
    assert np.abs(pixels[..., :3] / 255.0 - np.clip(srgb, 0, 1)).mean() < 0.01


def test_500_preview_refreshes_leave_gl_objects_and_memory_flat(bpy_mod, fresh):
    from addon.blender import glthread, preview
    bpy_mod.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "primitives.json"))
    _small(bpy_mod, 8, 6)
    sphere = bpy_mod.data.objects["Sphere"]

    def rss():
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * 4
    for i in range(50):
        sphere.location.x = 0.01 * i
        bpy_mod.ops.sdf.preview_refresh()
    objects, before = glthread.renderer().gl_object_count(), rss()
    compiles = _stats(bpy_mod)["program_compiles"]
    for i in range(500):
        sphere.location.x = 0.01 * (i % 50)
        bpy_mod.ops.sdf.preview_refresh()
    assert glthread.renderer().gl_object_count() == objects
    assert _stats(bpy_mod)["program_compiles"] == compiles
    assert rss() - before < 16 * 1024, "more than 16 MiB grew over 500 refreshes"


def test_bad_inputs_in_blender_report_and_lose_nothing(bpy_mod, fresh, tmp_path, monkeypatch):
    bpy_mod.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "sponza.json"))
    _small(bpy_mod, 16, 9)
    before = sorted(o.name for o in bpy_mod.data.objects)
    with pytest.raises(RuntimeError, match="not found"):
        bpy_mod.ops.sdf.load_preset(filepath=str(tmp_path / "missing.json"))
    bad = ROOT / "tests" / "fixtures" / "bad_presets"
    expected = json.loads((bad / "expected.json").read_text())
    for name, fragment in expected.items():      # malformed, truncated, unknown keys and kinds, ranges, NaN
        with pytest.raises(RuntimeError, match=re.escape(fragment)):
            bpy_mod.ops.sdf.load_preset(filepath=str(bad / name))
    assert sorted(o.name for o in bpy_mod.data.objects) == before
    with pytest.raises(RuntimeError, match="does not exist"):
        bpy_mod.ops.sdf.export_render(filepath=str(tmp_path / "no_dir" / "x.exr"))
    with pytest.raises(RuntimeError, match="cannot write"):
        bpy_mod.ops.sdf.export_render(filepath="/proc/self/x.exr")
    # an export that fails while rendering leaves the existing file as it was
    keep = tmp_path / "keep.exr"
    keep.write_bytes(b"old")
    with monkeypatch.context() as m:
        _break_the_shader(m)
        with pytest.raises(RuntimeError, match="generated/map.glsl:"):
            bpy_mod.ops.sdf.export_render(filepath=str(keep))
    assert keep.read_bytes() == b"old"
    assert sorted(q.name for q in tmp_path.iterdir()) == ["keep.exr"], "no temporary file left behind"
    with pytest.raises(RuntimeError):
        bpy_mod.ops.sdf.save_preset(filepath=str(tmp_path / "no_dir" / "p.json"))


def test_export_comparison_without_scikit_image(bpy_mod, fresh, tmp_path, monkeypatch):
    """The extension bundles no scikit-image: the comparison still writes everything, SSIM left out."""
    import sys
    monkeypatch.setitem(sys.modules, "skimage", None)
    monkeypatch.setitem(sys.modules, "skimage.metrics", None)
    bpy_mod.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "primitives.json"))
    _small(bpy_mod, 32, 18)
    assert bpy_mod.ops.sdf.export_render(filepath=str(tmp_path / "f.exr"), compare=True) == {"FINISHED"}
    m = json.loads((tmp_path / "f_metrics.json").read_text())
    assert m["ssim"] is None and m["psnr"] > 20 and m["converged"]["flip"] > 0


def test_an_operators_operands_are_a_list_with_a_filter(bpy_mod, fresh):
    """The SDF Node panel lists an operator's operands with a UIList (Blender's filter and scroll): its
    filter keeps the operator's children, in operand order, and the name filter narrows them."""
    from addon.blender import ui
    bpy_mod.ops.sdf.add_primitive(kind="union")
    union = bpy_mod.context.active_object
    kids = []
    for i, kind in enumerate(("sphere", "box", "torus", "sphere")):
        bpy_mod.ops.sdf.add_primitive(kind=kind)
        o = bpy_mod.context.active_object
        o.parent = union
        o.name = f"Operand {'ABCD'[i]}"
        o.sdf.order = 3 - i
        kids.append(o)
    bpy_mod.ops.sdf.add_primitive(kind="cone")          # not an operand
    objects = bpy_mod.data.objects
    flags, order = ui.operand_filter(objects, union, "", 1)
    shown = [o.name for o, f in zip(objects, flags) if f]
    assert sorted(shown) == sorted(k.name for k in kids)
    by_position = sorted((order[i], objects[i].name) for i in range(len(objects)) if flags[i])
    assert [name for _, name in by_position] == ["Operand D", "Operand C", "Operand B", "Operand A"]
    flags, _ = ui.operand_filter(objects, union, "b", 1)
    assert [o.name for o, f in zip(objects, flags) if f] == ["Operand B"]
    assert hasattr(bpy_mod.types, "SDF_UL_operands")
    bpy_mod.context.window_manager.sdf_operand_index = list(objects).index(kids[0])
    assert ui._chosen_operand(bpy_mod.context, union) == kids[0]


def test_export_is_a_final_render_and_blend_relative_paths_resolve(bpy_mod, fresh, tmp_path):
    """Issue 25, item 4: Export SDF Render took the preview's resolution percentage (25 % gave a 40x22
    EXR of a 160x90 scene) and its 1 sample; it renders the scene's output resolution at the panel's
    Render Samples. `//` paths in Export, Save Preset and Load Preset are the .blend's folder."""
    bpy = bpy_mod
    bpy.ops.sdf.load_preset(filepath=str(ROOT / "presets" / "primitives.json"))
    _small(bpy, 160, 90)
    s = bpy.context.scene.sdf_preview
    s.resolution_percentage, s.spp, s.render_spp = 25, "1", "4"
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "shot.blend"))
    assert bpy.ops.sdf.export_render(filepath="//final.exr", compare=True) == {"FINISHED"}
    from addon.core.imagefile import read_image
    img = read_image(tmp_path / "final.exr")
    assert img["rgb"].shape[:2] == (90, 160)
    m = json.loads((tmp_path / "final_metrics.json").read_text())
    assert (m["width"], m["height"]) == (160, 90)
    from addon.blender.export import final_render
    model, _settings, size = final_render(bpy.context.scene)
    assert size == (160, 90) and model.render.spp == 4
    assert bpy.ops.sdf.save_preset(filepath="//look.json") == {"FINISHED"}
    assert (tmp_path / "look.json").is_file()
    assert bpy.ops.sdf.load_preset(filepath="//look.json") == {"FINISHED"}


def test_an_instanced_scene_with_cell_lists_renders_inside_blender(bpy_mod, fresh):
    """A scene past INSTANCED_FROM nodes, with its cells' lists, where Blender's Python has no SciPy
    (the bare bpy of `make matrix`, as an installed extension): the cells' floor used SciPy's
    distance transform and failed there; core/mathutil.distance_transform falls back to numpy."""
    from addon.blender import preview
    from addon.gpu.renderer import INSTANCED_FROM
    for i in range(INSTANCED_FROM + 4):
        bpy_mod.ops.sdf.add_primitive(kind="sphere", location=(i % 8 - 3.5, i // 8 - 3.0, 0.5))
    bpy_mod.context.scene.sdf_preview.shadows = True
    _small(bpy_mod, 48, 27)
    stats = preview.render_now(bpy_mod.context.scene)
    assert stats.layout == "instanced" and stats.nan_pixels == 0
