"""Keyframes in presets (core/animation.py, core/preset.py): validation, posing without Blender,
saving. That Blender evaluates the same keys to the same bits is tests/blender/test_animation_bpy.py."""
import json
from pathlib import Path

import numpy as np
import pytest

from addon.core import animation, preset
from addon.core.errors import PresetError

ANIMATED = Path(__file__).resolve().parents[1] / "fixtures" / "animation" / "moving_ball.json"


def _raw():
    return json.loads(ANIMATED.read_text())


def test_the_fixture_poses_as_written_by_hand():
    scene = preset.load(ANIMATED)
    assert {(t.target, t.name, t.path) for t in scene.animation} == {
        ("camera", "", "lens"), ("light", "Sun", "energy"), ("object", "Ball", "location"),
        ("object", "Ball", "params.radius"), ("object", "Box", "material.color")}
    for f in range(0, 9):
        p = animation.pose(scene, f)
        k = min(max(f, 1), 6) - 1
        nodes = {n.name: n for n in p.walk()}
        assert nodes["Ball"].transform.location == (-1.5 + 0.5 * k, 0.0, 1.0)
        assert nodes["Ball"].param_dict["radius"] == 0.75 + 0.125 * k
        assert p.camera.lens == 40 + k and p.lights[0].energy == 3 + 0.25 * k
        assert nodes["Box"].material.color == pytest.approx((0.2, 0.4, 0.8) if f < 4 else (0.9, 0.8, 0.1))
        assert nodes["Ground"] is scene.objects[0], "what does not animate is the same node"
        assert p.animation == ()


def test_linear_keys_between_frames_and_constant_extrapolation():
    tr = animation.Track("object", "A", "material.roughness", ((2.0, 0.25), (6.0, 0.75)), "LINEAR")
    assert [tr.value_at(f) for f in (0, 2, 3, 4.5, 6, 100)] == [0.25, 0.25, 0.375, 0.5625, 0.75, 0.75]
    c = animation.Track("object", "A", "material.roughness", ((2.0, 0.25), (6.0, 0.75)), "CONSTANT")
    assert [c.value_at(f) for f in (1, 2, 5.99, 6)] == [0.25, 0.25, 0.25, 0.75]


def test_the_float32_arithmetic_is_blenders_order():
    """change * time / duration + begin in float32: not the float64 result rounded once."""
    tr = animation.Track("object", "A", "location", ((1.0, (0.3, 0, 0)), (4.0, (1.7, 0, 0))), "LINEAR")
    f32 = np.float32
    want = f32(f32(f32(f32(1.7) - f32(0.3)) * f32(2.0)) / f32(3.0)) + f32(0.3)
    assert tr.value_at(3)[0] == float(f32(want))


def test_bezier_keys_need_blender_and_say_so():
    raw = _raw()
    raw["objects"][1]["animation"]["location"].pop("interpolation")      # Blender's default: BEZIER
    scene = preset.from_dict(raw, "anim.json")
    with pytest.raises(PresetError, match=r"anim.json: objects\[1\] 'Ball'.animation.location: BEZIER .*drop --no-blender"):
        animation.pose(scene, 2)


@pytest.mark.parametrize("edit, fragment", [
    (lambda r: r["objects"][1]["animation"].update(size={"keys": [[1, 1]]}), "unknown channel 'size'"),
    (lambda r: r["objects"][2]["animation"].update({"params.radius": {"keys": [[1, 1]]}}), "unknown channel 'params.radius'"),
    (lambda r: r["objects"][1]["animation"]["location"].update(keys=[[3, [0, 0, 0]], [2, [0, 0, 1]]]),
     r"keys\[1\]\[0\]: frame 2 is not after"),
    (lambda r: r["objects"][1]["animation"]["location"].update(keys=[[1, [0, 0]]]), "list of 3 numbers"),
    (lambda r: r["objects"][1]["animation"]["location"].update(keys=[]), "non-empty list"),
    (lambda r: r["objects"][1]["animation"]["location"].update(interpolation="EASE"), "expected one of CONSTANT"),
    (lambda r: r["objects"][1]["animation"]["params.radius"].update(keys=[[1, -1]]), "radius"),
    (lambda r: r["objects"][1]["animation"]["location"].update(ease=1), "unknown key 'ease'"),
    (lambda r: r["camera"]["animation"]["lens"].update(keys=[[1, 0.5]]), "below its minimum"),
    (lambda r: r["render"].update(frame_end=0), "before frame_start"),
    (lambda r: r["objects"][1].update(animation=[1]), "must be an object of channels"),
])
def test_bad_animation_is_one_line_naming_where(edit, fragment):
    raw = _raw()
    edit(raw)
    with pytest.raises(PresetError, match=fragment) as e:
        preset.from_dict(raw, "anim.json")
    assert str(e.value).startswith("anim.json: ") and "\n" not in str(e.value)


def test_saving_keeps_the_keys_and_the_frame_range():
    scene = preset.load(ANIMATED)
    again = preset.loads(preset.dumps(scene), "again.json")
    assert again == scene and again.animation == scene.animation
    d = preset.to_dict(scene)
    assert d["render"]["frame_start"] == 1 and d["render"]["frame_end"] == 6
    assert d["objects"][1]["animation"]["params.radius"] == {"keys": [[1, 0.75], [6, 1.375]], "interpolation": "LINEAR"}
    assert "frame_start" not in preset.to_dict(preset.load("primitives"))["render"], "old presets save as before"


def test_every_channel_core_animation_knows_is_one_a_preset_takes():
    """The preset's channel validators and core/animation.CHANNELS (which Blender's data paths
    follow) name the same channels."""
    sample = {"vec3": [0.5, 0.25, 0.125], "float": 0.5}
    raw = _raw()
    raw["camera"]["animation"] = {c: {"keys": [[1, sample[k]], [2, sample[k]]]}
                                  for c, (k, _) in animation.CHANNELS["camera"].items() if c != "lens"}
    raw["camera"]["animation"]["lens"] = {"keys": [[1, 35]]}
    raw["lights"][0]["animation"] = {c: {"keys": [[1, sample[k]]]} for c, (k, _) in animation.CHANNELS["light"].items()}
    raw["objects"][1]["animation"] = {c: {"keys": [[1, sample[k]]]} for c, (k, _) in animation.CHANNELS["object"].items()}
    raw["objects"][1]["animation"]["params.radius"] = {"keys": [[1, 0.5]]}
    scene = preset.from_dict(raw, "all.json")
    got = {(t.target, t.path) for t in scene.animation}
    want = {(target, c) for target in ("camera", "light", "object") for c in animation.CHANNELS[target]}
    assert got == want | {("object", "params.radius")}
