"""What a preset may hold (issue 24, items 3 to 5): names Blender keeps as they are, lights and
objects of distinct names, numbers the renderer's 32-bit floats hold, integers and nesting of a
sensible size; each refusal one line that says where, through the command line exit code 2."""
import json

import pytest

from addon.core import preset
from addon.core.errors import PresetError
from tests.helpers import run_main


def _doc(objects=None, lights=None, **top):
    d = {"format": "sdf-preview-preset", "version": 1, "name": "t",
         "camera": {"location": [0, -6, 1], "rotation_euler": [1.5, 0, 0]},
         "objects": objects if objects is not None else [{"name": "Ball", "kind": "sphere"}]}
    if lights is not None:
        d["lights"] = lights
    d.update(top)
    return d


def _refused(doc_or_text, *fragments):
    text = doc_or_text if isinstance(doc_or_text, str) else json.dumps(doc_or_text)
    with pytest.raises(PresetError) as e:
        preset.loads(text, "t.json")
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("t.json"), msg
    for f in fragments:
        assert f in msg, msg
    return msg


@pytest.mark.parametrize("name, fragment", [
    ("x" * 64, "64 bytes of UTF-8; Blender keeps at most 63"),
    ("é" * 32, "64 bytes of UTF-8"),
    ("a\u0000b", "control character U+0000"),
    ("tab\there", "control character U+0009"),
    ("\ud800", "lone surrogate"),
])
def test_names_blender_would_rewrite_are_refused(name, fragment):
    _refused(_doc([{"name": name, "kind": "sphere"}]), "objects[0].name", fragment)
    _refused(_doc(lights=[{"type": "POINT", "name": name}]), "lights[0].name", fragment)


def test_a_name_of_63_bytes_is_kept():
    name = "é" * 31 + "x"
    assert preset.loads(json.dumps(_doc([{"name": name, "kind": "sphere"}]))).objects[0].name == name


def test_a_light_named_like_an_object_or_another_light_is_refused():
    _refused(_doc(lights=[{"type": "POINT", "name": "Ball"}]), "lights[0].name", "also the name of objects 'Ball'")
    _refused(_doc(lights=[{"type": "POINT", "name": "L"}, {"type": "SUN", "name": "L"}]), "lights[1].name",
             "also the name of lights[0]")


def test_default_light_names_step_aside():
    scene = preset.loads(json.dumps(_doc([{"name": "Point0", "kind": "sphere"}],
                                         lights=[{"type": "POINT"}, {"type": "POINT", "name": "Point0.001"}])))
    assert [li.name for li in scene.lights] == ["Point0.002", "Point0.001"]


@pytest.mark.parametrize("value", [1e39, -3.5e38, 1e308])
def test_numbers_beyond_float32_are_refused(value):
    _refused(_doc([{"name": "Ball", "kind": "sphere", "location": [value, 0, 0]}]),
             "objects[0] 'Ball'.location[0]", "too large for the renderer's 32-bit floats")


def test_integers_of_thousands_of_digits_are_one_line():
    text = json.dumps(_doc()).replace('"version": 1', '"version": ' + "9" * 5000)
    _refused(text, "an integer of 5000 digits")
    assert preset.loads(json.dumps(_doc()).replace('[0, -6, 1]', '[0, -6, 1' + '0' * 25 + ']'), "t.json")


def test_json_nested_100000_deep_is_one_line():
    _refused('{"format": ' + "[" * 100_000 + "]" * 100_000 + "}", "nested too deep")


def test_through_the_command_line_exit_2(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(_doc(lights=[{"type": "POINT", "name": "Ball"}])))
    code, _, err = run_main("render", "--preset", p, "--no-blender", "--out", tmp_path / "a.png")
    assert code == 2 and err.count("\n") == 1 and "also the name of" in err
    assert not (tmp_path / "a.png").exists()


def test_save_refuses_a_scene_that_would_not_load(tmp_path):
    import dataclasses
    scene = preset.loads(json.dumps(_doc()))
    bad = dataclasses.replace(scene, name="x" * 80)
    with pytest.raises(PresetError, match="not saved, the preset would not load"):
        preset.save(bad, tmp_path / "p.json")
    assert not (tmp_path / "p.json").exists()
