"""Every value a user sets in Blender is checked where it is described (issue 24, items 4 and 5):
a NaN twist rate, colour or world strength, an infinite sun energy, a NaN scale, operators nested
too deep: the preview and the export refuse with one line naming the object, the last good image
stays, and Save Preset writes nothing."""
from __future__ import annotations

import math

import pytest

from addon.core.errors import SDFError


def _scene(bpy):
    bpy.ops.sdf.add_primitive(kind="twist", location=(0, 0, 0))
    twist = bpy.context.active_object
    bpy.ops.sdf.add_primitive(kind="box", location=(0, 0, 0))
    box = bpy.context.active_object
    box.parent = twist
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    bpy.context.scene.collection.objects.link(sun)
    bpy.context.scene.world = bpy.data.worlds.new("World")
    return twist, box, sun


def _spoil(bpy, what, twist, box, sun):
    if what == "twist rate":
        twist.sdf.params_twist.rate = math.nan
    elif what == "colour":
        box.sdf.color = (math.nan, 0.5, 0.5)
    elif what == "world strength":
        from addon.blender.build import ensure_world_nodes
        ensure_world_nodes(bpy.context.scene.world)
        from addon.blender.names import world_background
        world_background(bpy.context.scene.world).inputs["Strength"].default_value = math.nan
    elif what == "sun energy":
        sun.data.energy = math.inf
    elif what == "scale":
        box.scale = (math.nan, 1, 1)


CASES = [("twist rate", "object 'Twist"), ("colour", "object 'Box"), ("world strength", "world 'World'"),
         ("sun energy", "light 'Sun'"), ("scale", "object 'Box")]


@pytest.mark.parametrize("what, where", CASES)
def test_a_value_blender_lets_through_is_refused_with_one_line(fresh, bpy_mod, tmp_path, what, where):
    bpy = bpy_mod
    from addon.blender import preview
    from addon.blender.extract import read_scene
    twist, box, sun = _scene(bpy)
    read_scene(bpy.context.scene)                      # fine as built
    _spoil(bpy, what, twist, box, sun)
    with pytest.raises(SDFError) as e:
        read_scene(bpy.context.scene)
    msg = str(e.value)
    assert "\n" not in msg and where in msg, msg
    with pytest.raises(SDFError):
        preview.render_now(bpy.context.scene)
    assert where in bpy.context.scene.sdf_preview.last_error
    out = tmp_path / "p.json"
    with pytest.raises(RuntimeError, match=where):       # bpy raises what the operator reports as an error
        bpy.ops.sdf.save_preset(filepath=str(out))
    assert not out.exists(), "Save Preset wrote nothing"


def test_the_last_good_preview_stays(fresh, bpy_mod):
    bpy = bpy_mod
    import numpy as np
    from addon.blender import preview
    twist, box, sun = _scene(bpy)
    bpy.context.scene.sdf_preview.preview_percentage = 10 if hasattr(bpy.context.scene.sdf_preview,
                                                                    "preview_percentage") else 100
    preview.render_now(bpy.context.scene)
    img = bpy.data.images[preview.IMAGE_NAME]
    before = np.array(img.pixels[:])
    twist.sdf.params_twist.rate = math.nan
    with pytest.raises(SDFError):
        preview.render_now(bpy.context.scene)
    assert np.array_equal(np.array(img.pixels[:]), before)


def test_operators_nested_too_deep_are_one_line(fresh, bpy_mod):
    bpy = bpy_mod
    from addon.blender.extract import read_scene
    from addon.core.preset import MAX_DEPTH
    parent = None
    for i in range(MAX_DEPTH + 1):
        bpy.ops.sdf.add_primitive(kind="union", location=(0, 0, 0))
        u = bpy.context.active_object
        u.parent = parent
        parent = u
    bpy.ops.sdf.add_primitive(kind="sphere", location=(0, 0, 0))
    bpy.context.active_object.parent = parent
    with pytest.raises(SDFError, match=f"nested under {MAX_DEPTH + 1} SDF operators"):
        read_scene(bpy.context.scene)
    leaf = bpy.context.active_object
    leaf.parent = parent.parent                            # one level less: it is read
    bpy.data.objects.remove(parent)
    assert read_scene(bpy.context.scene).node_count == MAX_DEPTH + 1


def test_a_stretch_beyond_what_renders_right_is_refused_in_the_preview(fresh, bpy_mod):
    """Issue 24, item 8: an empty scaled 10,000:1 whose kind cannot take the scale (a torus) is
    refused by name (flatten.MAX_SCALE_RATIO); a sphere scaled 10:1 renders, as an ellipsoid."""
    bpy = bpy_mod
    from addon.blender import preview
    bpy.ops.sdf.add_primitive(kind="sphere", location=(0, 0, 1))
    bpy.context.active_object.scale = (1.0, 1.0, 0.1)
    preview.render_now(bpy.context.scene)
    assert not bpy.context.scene.sdf_preview.last_error
    bpy.ops.sdf.add_primitive(kind="torus", location=(1, 0, 1))
    ring = bpy.context.active_object
    ring.scale = (1.0, 1.0, 1e-4)
    with pytest.raises(SDFError) as e:
        preview.render_now(bpy.context.scene)
    assert f"object '{ring.name}'" in str(e.value) and "stretches one axis" in str(e.value)
    assert ring.name in bpy.context.scene.sdf_preview.last_error
