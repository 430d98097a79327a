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
        assert rna.description.lower().startswith(spec.help[:30].lower()), prop
        if spec.lo is not None:
            assert (rna.hard_min, rna.hard_max) == pytest.approx((spec.lo, spec.hi)), prop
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
    assert p.early_eps == pytest.approx(TraceSettings.spec("early_eps").hi)
