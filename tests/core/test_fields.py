"""One description for every value a user sets (core/fields.py): a kind's parameters, the tracer's
settings, the scene's transform, material, camera, light, world and render settings. The preset
checks, the animation channels' ranges, the settings' validation and the command line's flags all
derive from it (Blender's properties: tests/blender/test_settings_panel.py)."""
from __future__ import annotations

import argparse
import dataclasses
import json
import math

import pytest

from addon.commands.common import add_field_flag, render_flags
from addon.core import catalog, preset
from addon.core.errors import PresetError, RenderError
from addon.core.fields import Applies, Field, described, validate_record, value
from addon.core.scene import Camera, Light, Material, RenderSettings, Transform, World
from addon.gpu.settings import TraceSettings
from tests.helpers import run_main

RECORDS = {"camera": Camera, "render": RenderSettings, "world": World}


def _preset(**changes) -> dict:
    raw = json.loads((preset.PRESET_DIR / "primitives.json").read_text())
    for key, value_ in changes.items():
        raw.setdefault(key, {}).update(value_)
    return raw


def _out_of_range(fd: Field):
    """A value of the field's type just past its maximum (or below its minimum)."""
    if fd.max is not None:
        x = fd.max + (1 if fd.base == "int" else max(abs(fd.max) * 1e-3, 1e-3))
    else:
        x = fd.min - (1 if fd.base == "int" else max(abs(fd.min) * 1e-3, 1e-3))
    return [x] * fd.size if fd.is_vector else x


RANGED = [(where, name) for where, cls in RECORDS.items() for name, fd in cls.FIELDS.items()
          if (fd.min is not None or fd.max is not None) and not fd.choices]


@pytest.mark.parametrize("where,name", RANGED, ids=[f"{w}.{n}" for w, n in RANGED])
def test_a_preset_takes_each_records_range_from_its_description(where, name):
    fd = RECORDS[where].FIELDS[name]
    with pytest.raises(PresetError, match=rf"{where}\.{name}(\[0\])? is .*, (above its maximum|below its minimum)"):
        preset.from_dict(_preset(**{where: {name: _out_of_range(fd)}}))
    inside = fd.max if fd.max is not None else fd.min
    if name not in ("clip_start", "clip_end", "frame_start", "frame_end"):     # (checked against each other)
        ok = preset.from_dict(_preset(**{where: {name: [inside] * fd.size if fd.is_vector else inside}}))
        got = getattr(getattr(ok, where), name)
        assert got == pytest.approx(tuple([inside] * fd.size) if fd.is_vector else inside, rel=1e-6)


LIGHT_RANGED = [name for name, fd in Light.FIELDS.items() if fd.min is not None and not fd.choices]


@pytest.mark.parametrize("name", LIGHT_RANGED)
def test_a_lights_values_and_the_types_they_apply_to_come_from_its_description(name):
    fd = Light.FIELDS[name]
    ltype = fd.applies.values[0] if fd.applies else "POINT"
    light = {"type": ltype, name: _out_of_range(fd)}
    with pytest.raises(PresetError, match=rf"lights\[0\]\.{name}(\[0\])? is .*(above its maximum|below its minimum)"):
        preset.from_dict({**_preset(), "lights": [light]})
    if fd.applies:          # a value another type does not read is not a key of that type
        other = next(t for t in ("SUN", "POINT", "SPOT", "AREA") if t not in fd.applies.values)
        with pytest.raises(PresetError, match=f"unknown key '{name}'"):
            preset.from_dict({**_preset(), "lights": [{"type": other, name: fd.default}]})


@pytest.mark.parametrize("record", [Camera, Light, Material, RenderSettings, Transform, World, TraceSettings])
def test_every_number_refuses_what_is_not_finite(record):
    for fd in record.FIELDS.values():
        if fd.base not in ("float", "int") or fd.choices:
            continue
        for bad in (math.nan, math.inf):
            with pytest.raises(PresetError, match="must be finite"):
                fd.validate([bad] * fd.size if fd.is_vector else bad, fd.name)


def test_the_animation_channels_take_the_ranges_of_the_values_they_animate():
    raw = _preset()
    raw["camera"]["animation"] = {"lens": {"keys": [[1, 50.0], [10, Camera.FIELDS["lens"].max * 2]]}}
    with pytest.raises(PresetError, match=r"camera\.animation\.lens\.keys\[1\]\[1\] is .*above its maximum 5000 mm"):
        preset.from_dict(raw)
    raw = _preset()
    raw["objects"][0]["animation"] = {"material.roughness": {"keys": [[1, 0.5], [2, 1.5]]}}
    with pytest.raises(PresetError, match="above its maximum 1"):
        preset.from_dict(raw)


def test_a_kinds_parameters_and_the_tracers_settings_are_the_same_description():
    assert catalog.Param is Field
    assert all(isinstance(p, Field) for k in catalog.kinds() for p in k.params)
    assert all(isinstance(fd, Field) for fd in TraceSettings.FIELDS.values())
    with pytest.raises(RenderError, match="setting lowres_factor is 9, above its maximum 8"):
        TraceSettings(lowres_factor=9).validated()
    assert TraceSettings.FIELDS["scale_factor"].applies == Applies("head_start", ("paper",))


def test_the_command_line_offers_the_render_settings_their_descriptions_mark(tmp_path):
    code, out, _ = run_main("render", "--help")
    text = " ".join(out.split())
    for fd in render_flags():
        flag = "--" + fd.name.replace("_", "-")
        assert flag + " " in text or flag + "]" in text, flag
        if fd.base == "bool":
            assert "--no-" + flag[2:] in text
    assert "--spp {1,4,16}" in text and "(with --head-start paper)" in text
    code, _, err = run_main("render", "--preset", "primitives", "--no-blender", "--size", "16x9",
                            "--fog-density", "1000", "--out", str(tmp_path / "x.png"))
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--fog-density is 1000.0, above its maximum 100" in err
    code, _, err = run_main("render", "--preset", "primitives", "--no-blender", "--size", "16x9", "--fog-density",
                            "0.5", "--no-shadows", "--ambient-occlusion", "--stats", str(tmp_path / "s.json"),
                            "--out", str(tmp_path / "y.png"))
    assert code == 0, err
    stats = json.loads((tmp_path / "s.json").read_text())
    assert stats["shadows"] is False          # the preset casts shadows; the flag turned them off


def test_a_new_value_is_one_line_and_every_consumer_has_it():
    """A render option added as one `value(...)` line is checked, offered and described."""
    @described
    @dataclasses.dataclass(frozen=True)
    class Options:
        exposure: float = value(0.0, "exposure in stops", min=-10.0, max=10.0, cli="main")
    fd = Options.FIELDS["exposure"]
    assert (fd.name, fd.type, fd.default, fd.display_name) == ("exposure", "float", 0.0, "Exposure")
    assert validate_record(Options, {"exposure": 2.0}, "render") == {"exposure": 2.0}
    with pytest.raises(PresetError, match=r"render\.exposure is 11\.0, above its maximum 10"):
        validate_record(Options, {"exposure": 11.0}, "render")
    ap = argparse.ArgumentParser()
    add_field_flag(ap, fd, "0")
    assert ap.parse_args(["--exposure", "1.5"]).exposure == 1.5
    assert "exposure in stops (default 0, -10 to 10)" in " ".join(ap.format_help().split())
