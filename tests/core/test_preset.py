"""Presets: every error names the file, the key and the value; round trips are lossless."""
import json
from pathlib import Path

import pytest

from addon.core import preset
from addon.core.errors import OutputError, PresetError

BAD = Path(__file__).resolve().parents[1] / "fixtures" / "bad_presets"
EXPECTED = json.loads((BAD / "expected.json").read_text())


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_preset_is_one_clear_error(name):
    with pytest.raises(PresetError) as e:
        preset.load(BAD / name)
    msg = str(e.value)
    assert EXPECTED[name] in msg
    assert name in msg, "the message names the file"
    assert "\n" not in msg


NONFINITE_PRESET = """{"format": "sdf-preview-preset", "version": 1, "name": "Bad",
 "camera": {"location": [0, -6, 1], "rotation_euler": [1.4, 0, 0]},
 "lights": [{"type": "SUN", "energy": 3}, {"type": "POINT", "location": [0, 0, 4], "energy": ENERGY}],
 "objects": [{"name": "Group", "kind": "union"},
             {"name": "Ball", "kind": "sphere", "parent": "Group", "params": {"radius": RADIUS},
              "location": [0, 0, 1], "scale": [1, SCALE, 1]}]}"""


@pytest.mark.parametrize("constant", ["NaN", "Infinity", "-Infinity"])
@pytest.mark.parametrize("placeholder, where", [
    ("RADIUS", "objects[1] 'Ball'.params.radius"),        # a node parameter
    ("SCALE", "objects[1] 'Ball'.scale[1]"),              # a transform
    ("ENERGY", "lights[1].energy"),                       # a light
])
def test_a_non_finite_number_names_the_object_and_key(constant, placeholder, where):
    text = NONFINITE_PRESET
    for name in ("RADIUS", "SCALE", "ENERGY"):
        text = text.replace(name, constant if name == placeholder else "1")
    with pytest.raises(PresetError) as e:
        preset.loads(text, "bad.json")
    assert str(e.value) == (f"bad.json: {where}: non-finite number {constant} is not allowed in a preset; "
                            "write a finite number")


def test_every_fixture_is_listed():
    assert {p.name for p in BAD.glob("*.json")} - {"expected.json"} == set(EXPECTED)


def test_missing_preset_names_the_builtins():
    with pytest.raises(PresetError, match="not found.*built-in presets: .*primitives"):
        preset.load("no_such_preset")


@pytest.mark.parametrize("path", sorted(preset.PRESET_DIR.glob("*.json")), ids=lambda p: p.stem)
def test_builtin_presets_validate_and_round_trip(path):
    scene = preset.load(path)
    again = preset.from_dict(json.loads(preset.dumps(scene)), "round trip")
    assert again == scene
    assert preset.to_dict(again) == preset.to_dict(scene)


def test_contract_example_loads():
    example = {
        "format": "sdf-preview-preset", "version": 1, "name": "One sphere",
        "camera": {"location": [0, -6, 1], "rotation_euler": [1.4, 0, 0], "type": "PERSP", "lens": 50,
                   "sensor_width": 36, "sensor_fit": "AUTO", "shift_x": 0, "shift_y": 0,
                   "clip_start": 0.1, "clip_end": 100},
        "render": {"resolution": [640, 360]},
        "world": {"color": [0.05, 0.05, 0.05]},
        "lights": [{"type": "SUN", "rotation_euler": [0.6, 0.2, 0.4], "color": [1, 1, 1], "energy": 3,
                    "angle": 0.05}],
        "objects": [{"name": "Ball", "kind": "sphere", "params": {"radius": 1.0}, "location": [0, 0, 1],
                     "rotation_euler": [0, 0, 0], "scale": [1, 1, 1], "material": {"color": [0.8, 0.2, 0.2]}}],
    }
    scene = preset.from_dict(example)
    assert scene.objects[0].param("radius") == 1.0
    assert scene.render.resolution == (640, 360)
    assert scene.lights[0].type == "SUN"
    # written back, the values are what the user typed (float32-shortest), not 0.10000000149
    out = preset.to_dict(scene)
    assert out["camera"]["clip_start"] == 0.1
    assert out["objects"][0]["material"]["color"] == [0.8, 0.2, 0.2]


def test_operands_keep_their_order():
    d = json.loads(preset.dumps(preset.load("primitives")))
    d["objects"] = [{"name": "Cut", "kind": "subtraction"},
                    {"name": "Base", "kind": "box", "parent": "Cut"},
                    {"name": "Hole", "kind": "sphere", "parent": "Cut"}]
    scene = preset.from_dict(d)
    assert [c.name for c in scene.objects[0].children] == ["Base", "Hole"]


def test_save_is_atomic(tmp_path):
    target = tmp_path / "scene.json"
    target.write_text("precious")
    scene = preset.load("primitives")
    with pytest.raises(OutputError):
        preset.save(scene, tmp_path / "missing_folder" / "x.json")
    preset.save(scene, target)
    assert preset.load(target) == scene
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")], "no temporary file left behind"
