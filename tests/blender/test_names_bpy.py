"""Names through Blender (issue 24, item 3): a preset built into a file whose names are taken gets
its keys on the objects the build made (Blender suffixes their names), lights with default names
that an object holds step aside, and both paths (through Blender and without) see one scene."""
from __future__ import annotations

import json

import numpy as np

from addon.core import preset

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]
ANIMATED = ROOT / "tests" / "fixtures" / "animation" / "moving_ball.json"


def test_keys_land_on_the_objects_the_build_made_when_blender_renames_them(fresh, bpy_mod):
    bpy = bpy_mod
    from addon.blender.build import build_scene
    scene = fresh
    mine = bpy.data.objects.new("Ball", None)            # the user's own object holds the name
    scene.collection.objects.link(mine)
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    scene.collection.objects.link(sun)
    made = build_scene(preset.load(ANIMATED), scene)
    ball = next(o for o in made if o.name.startswith("Ball"))
    built_sun = next(o for o in made if o.type == "LIGHT")
    assert ball is not mine and ball.name != "Ball"
    assert mine.animation_data is None and sun.data.animation_data is None, "the user's objects are untouched"
    assert ball.animation_data is not None and ball.animation_data.action is not None
    assert built_sun.data.animation_data is not None
    scene.frame_set(6)
    assert tuple(round(x, 4) for x in ball.location) == (1.0, 0.0, 1.0)
    assert abs(built_sun.data.energy - 4.25) < 1e-5


def test_a_default_light_name_an_object_holds_gives_one_scene_both_ways(fresh, bpy_mod, tmp_path, renderer):
    from addon.blender.headless import load_preset
    doc = json.loads(ANIMATED.read_text())
    doc["objects"][1]["name"] = "Point1"                 # an object holds the unnamed light's default name
    doc["lights"].append({"type": "POINT", "location": [0, -3, 4], "energy": 300})
    p = tmp_path / "clash.json"
    p.write_text(json.dumps(doc))
    direct = preset.load(p)
    through = load_preset(p)
    assert sorted(li.name for li in direct.lights) == sorted(li.name for li in through.lights) == ["Point1.001", "Sun"]
    assert {n.name for n in through.walk()} == {"Ground", "Point1", "Box"}
    from addon.gpu.settings import TraceSettings
    a = renderer.render(direct, TraceSettings(method="sphere"), size=(48, 27)).rgba
    b = renderer.render(through, TraceSettings(method="sphere"), size=(48, 27)).rgba
    assert np.abs(a - b).max() < 1e-4
