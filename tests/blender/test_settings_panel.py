"""The panel's tracer properties take their range, default and tooltip from the settings'
descriptions (gpu/settings.py), and the preview reads each one into the setting it names."""
import pytest

from addon.gpu.settings import TraceSettings


def test_each_panel_property_has_its_settings_range_default_and_help(bpy_mod):
    from addon.blender.properties import PANEL_SETTINGS
    props = bpy_mod.types.Scene.bl_rna.properties["sdf_preview"].fixed_type.properties
    for prop, setting in PANEL_SETTINGS.items():
        spec, rna = TraceSettings.spec(setting), props[prop]
        default = getattr(TraceSettings(), setting)
        assert rna.default == pytest.approx(default) if not isinstance(default, str) else rna.default == default
        assert rna.description.lower().startswith(spec.description[:30].lower()), prop
        if spec.min is not None:
            assert (rna.hard_min, rna.hard_max) == pytest.approx((spec.min, spec.max)), prop
        if spec.choices:
            assert [i.identifier for i in rna.enum_items] == list(spec.choices), prop


def test_the_preview_reads_every_panel_property_into_its_setting(bpy_mod, fresh):
    from addon.blender.preview import trace_settings
    p = fresh.sdf_preview
    p.lowres_factor, p.scale_factor, p.early_eps = 8, 1.02, 0.1
    p.head_start_mode, p.cull, p.bounds = "paper", True, True
    s = trace_settings(fresh)
    assert (s.lowres_factor, s.head_start, s.cull, s.bounds) == (8, "paper", True, True)
    assert (s.scale_factor, s.early_eps) == pytest.approx((1.02, 0.1))
    p.early_eps = 1e9                                     # clamped to the setting's maximum
    assert p.early_eps == pytest.approx(TraceSettings.spec("early_eps").max)


def test_the_panel_puts_what_an_artist_sets_first_and_the_tracer_in_advanced(bpy_mod, fresh):
    """Issue 25, item 6: quality, samples, shadows and resolution come first; the method, head start
    and culling are in a collapsed Advanced sub-panel, each one a property the scene holds."""
    from addon.blender import ui
    from addon.blender.properties import PANEL_SETTINGS
    props = bpy_mod.types.Scene.bl_rna.properties["sdf_preview"].fixed_type.properties
    assert ui.ARTIST_SETTINGS[:2] == ("spp", "render_spp") and "method" not in ui.ARTIST_SETTINGS
    p = fresh.sdf_preview
    p.method, p.head_start_mode = "skipping", "paper"
    advanced = ui.advanced_settings(p)
    assert advanced[0] == "method" and {"cull", "bounds", "scale_factor"} <= set(advanced)
    assert set(PANEL_SETTINGS) <= set(advanced) | {"method"} | set(ui.ARTIST_SETTINGS)
    assert all(name in props for name in (*ui.ARTIST_SETTINGS, *advanced))
    sub = bpy_mod.types.VIEW3D_PT_sdf_preview_advanced
    assert sub.bl_parent_id == "VIEW3D_PT_sdf_preview" and "DEFAULT_CLOSED" in sub.bl_options
    p.method = "sphere"
    assert ui.advanced_settings(p) == ["method", "cull", "bounds"]


def test_the_status_names_what_an_artist_can_act_on():
    from addon.blender.ui import trouble_lines
    assert trouble_lines({"width": 10, "height": 10, "spp": 1}) == []
    lines = trouble_lines({"width": 10, "height": 10, "spp": 1, "nan_pixels": 3, "step_limit_samples": 5,
                           "capped_pixels": 2})
    assert lines == ["3 pixels are not numbers (NaN)", "5.00 % of the rays ran out of steps",
                     "2 pixels stopped at the driver's loop budget"]


def test_the_panels_render_values_and_the_materials_follow_their_descriptions(bpy_mod, fresh):
    """The panel's render values (core/scene.RenderSettings' fields, with the panel's own default or
    meaning where it differs) and an object's material (Material's fields) are properties made from
    the descriptions; the scene's render settings among them are read and written by them."""
    from addon.blender.extract import read_scene
    from addon.blender.properties import PANEL_VALUES, SCENE_RENDER_VALUES
    from addon.core.scene import Material, RenderSettings
    assert set(SCENE_RENDER_VALUES) == {fd.name for fd in RenderSettings.FIELDS.values() if fd.cli}
    scene_props = bpy_mod.types.Scene.bl_rna.properties["sdf_preview"].fixed_type.properties
    object_props = bpy_mod.types.Object.bl_rna.properties["sdf"].fixed_type.properties
    for props, described in ((scene_props, PANEL_VALUES), (object_props, Material.FIELDS)):
        for name, fd in described.items():
            rna = props[name]
            if fd.choices:
                assert [i.identifier for i in rna.enum_items] == [str(c) for c in fd.choices], name
                assert rna.default == str(fd.default), name
            elif fd.base in ("int", "float"):
                assert (rna.hard_min, rna.hard_max) == pytest.approx((fd.min, fd.max)), name
                default = rna.default_array[:] if fd.is_vector else rna.default
                assert default == pytest.approx(fd.default), name
            else:
                assert rna.default == fd.default, name
    p = fresh.sdf_preview
    p.spp, p.shadows, p.ambient_occlusion, p.fog_density = "4", False, True, 0.25
    r = read_scene(fresh).render
    assert (r.spp, r.shadows, r.ambient_occlusion, r.fog_density) == (4, False, True, pytest.approx(0.25))
