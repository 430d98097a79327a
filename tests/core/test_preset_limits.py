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
    doc = json.dumps(_doc()) .replace('"objects": [', '"render": {"resolution": [' + "4" * 401 + ', 10]}, "objects": [')
    _refused(doc, "an integer of 401 digits")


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


def _chain(depth):
    objs = [{"name": f"U{i}", "kind": "union", **({"parent": f"U{i - 1}"} if i else {})} for i in range(depth)]
    return objs + [{"name": "S", "kind": "sphere", "parent": f"U{depth - 1}"}]


def test_operators_nested_deeper_than_the_limit_are_one_line():
    """Issue 24, item 4: 320 deep was a RecursionError in the loader, flatten and `mesh`."""
    _refused(_doc(_chain(preset.MAX_DEPTH + 1)), "'S'", f"nested under {preset.MAX_DEPTH + 1} operators")
    _refused(_doc(_chain(5000)), f"nested under {preset.MAX_DEPTH + 1} operators")
    assert preset.loads(json.dumps(_doc(_chain(preset.MAX_DEPTH)))).node_count == preset.MAX_DEPTH + 1


def test_the_deepest_tree_allowed_renders_and_meshes(tmp_path):
    p = tmp_path / "deep.json"
    p.write_text(json.dumps(_doc(_chain(preset.MAX_DEPTH))))
    code, _, err = run_main("render", "--preset", p, "--no-blender", "--size", "32x18", "--out", tmp_path / "a.png")
    assert code == 0, err
    code, _, err = run_main("mesh", "--preset", p, "--resolution", "16", "--out", tmp_path / "m.ply")
    assert code == 0, err


@pytest.mark.parametrize("args, fragment", [
    (["--frames", "1-" + "9" * 5000, "--out", "{d}/f_####.png"], "has 5000 digits"),
    (["--size", "9" * 401 + "x10", "--out", "{d}/a.png"], "is outside 1x1 .. 16384x16384"),
    (["--size", "16384x16384", "--out", "{d}/a.png"], "render smaller"),
    (["--hit-eps", "nan", "--out", "{d}/a.png"], "setting hit_eps must be finite, got nan"),
    (["--scale-factor", "nan", "--out", "{d}/a.png"], "setting scale_factor must be finite, got nan"),
])
def test_bad_numbers_on_the_command_line_are_one_line(tmp_path, args, fragment):
    code, _, err = run_main("render", "--preset", "primitives", "--no-blender", *[a.format(d=tmp_path) for a in args])
    assert code == 2 and err.count("\n") == 1 and fragment in err, err
    assert len(err) < 400
    assert not list(tmp_path.iterdir())


def test_every_float_setting_refuses_nan():
    from dataclasses import fields, replace

    from addon.core.errors import RenderError
    from addon.gpu.settings import TraceSettings
    s = TraceSettings()
    floats = [f.name for f in fields(s) if isinstance(getattr(s, f.name), float)]
    assert "shadow_hardness_max" in floats
    for name in floats:
        with pytest.raises(RenderError, match=name):
            replace(s, **{name: float("nan")}).validated()
    with pytest.raises(RenderError, match="shadow_hardness_max"):
        replace(s, shadow_hardness_max=-1.0).validated()


def test_gallery_and_stress_check_their_output_first(tmp_path):
    code, _, err = run_main("gallery", "--readme", tmp_path / "missing.md", "--out", tmp_path / "g")
    assert code == 2 and "missing.md" in err and err.count("\n") == 1
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = run_main("stress", "--out", blocker / "s")        # a folder under a file: not writable
    assert code == 2 and "cannot write there" in err and err.count("\n") == 1, err
