"""What Blender hides, the preview hides; constraints and collection instances are read as Blender
evaluates them (issue 25, items 2 and 3). The live preview follows the viewport's visibility (H,
the eye and monitor icons, excluded collections); exports, bakes and farm renders follow a
render's (the render toggles of the object and its collections, excluded collections)."""
from __future__ import annotations

import numpy as np
import pytest


def _ball(bpy, name, location=(0, 0, 1), collection=None):
    bpy.ops.sdf.add_primitive(kind="sphere", location=location)
    obj = bpy.context.active_object
    obj.name = name
    if collection is not None:
        for c in list(obj.users_collection):
            c.objects.unlink(obj)
        collection.objects.link(obj)
    return obj


def _names(model):
    return sorted(n.name for n in model.objects)


def _read(bpy, purpose):
    from addon.blender.extract import read_scene
    bpy.context.view_layer.update()
    return read_scene(bpy.context.scene, purpose=purpose)


def _world_location(model, name):
    from addon.core import flatten
    flat = flatten.flatten(model)
    fn = next(f for f in flat.nodes if f.node.name == name)
    return fn.world[:3, 3]


@pytest.mark.parametrize("hide, viewport, render", [
    ("H", False, True),                    # hide_set: the viewport's, per view layer
    ("monitor", False, True),              # hide_viewport: disabled in viewports
    ("camera", True, False),               # hide_render: disabled in renders
    ("exclude", False, False),             # its collection excluded from the view layer
    ("collection eye", False, True),       # its collection hidden in the view layer
    ("collection render", True, False),    # its collection disabled in renders
])
def test_the_preview_and_the_renders_follow_blenders_visibility(fresh, bpy_mod, hide, viewport, render):
    bpy = bpy_mod
    col = bpy.data.collections.new("Props")
    bpy.context.scene.collection.children.link(col)
    _ball(bpy, "Kept", (0, 0, 1))
    ball = _ball(bpy, "Hidden", (2, 0, 1), collection=col)
    lc = bpy.context.view_layer.layer_collection.children["Props"]
    if hide == "H":
        ball.hide_set(True)
    elif hide == "monitor":
        ball.hide_viewport = True
    elif hide == "camera":
        ball.hide_render = True
    elif hide == "exclude":
        lc.exclude = True
    elif hide == "collection eye":
        lc.hide_viewport = True
    else:
        col.hide_render = True
    assert ("Hidden" in _names(_read(bpy, "viewport"))) == viewport
    assert ("Hidden" in _names(_read(bpy, "render"))) == render
    assert "Kept" in _names(_read(bpy, "viewport")) and "Kept" in _names(_read(bpy, "render"))


def test_a_hidden_light_casts_nothing_in_a_render(fresh, bpy_mod):
    bpy = bpy_mod
    _ball(bpy, "Ball")
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    bpy.context.scene.collection.objects.link(sun)
    assert [li.name for li in _read(bpy, "render").lights] == ["Sun"]
    sun.hide_render = True
    assert _read(bpy, "render").lights == ()
    assert [li.name for li in _read(bpy, "viewport").lights] == ["Sun"]


def test_the_live_reader_sees_a_hide_that_changed_no_object(fresh, bpy_mod):
    """H changes the view layer, not the object: the depsgraph handler passes SHOWN, and the reader
    compares what is shown before it trusts its cached tree."""
    bpy = bpy_mod
    from addon.blender.extract import SceneReader
    _ball(bpy, "A", (0, 0, 1))
    b = _ball(bpy, "B", (2, 0, 1))
    reader = SceneReader("viewport")
    assert _names(reader.read(bpy.context.scene)) == ["A", "B"]
    b.hide_set(True)
    bpy.context.view_layer.update()
    assert _names(reader.read(bpy.context.scene, {SceneReader.SHOWN})) == ["A"]
    assert reader.last_read == "full"
    b.hide_set(False)
    bpy.context.view_layer.update()
    assert _names(reader.read(bpy.context.scene, {SceneReader.SHOWN})) == ["A", "B"]
    # nothing shown changed: the cached tree, nothing re-read
    reader.read(bpy.context.scene, {SceneReader.SHOWN})
    assert reader.last_read == 0


def test_constraints_move_empties_cameras_and_lights_as_blender_draws_them(fresh, bpy_mod):
    bpy = bpy_mod
    target = bpy.data.objects.new("Target", None)
    bpy.context.scene.collection.objects.link(target)
    target.location = (3.0, 4.0, 0.5)
    ball = _ball(bpy, "Follower", (0, 0, 1))
    c = ball.constraints.new("COPY_LOCATION")
    c.target = target
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    bpy.context.scene.collection.objects.link(cam)
    bpy.context.scene.camera = cam
    cam.location = (0.0, -8.0, 2.0)
    track = cam.constraints.new("TRACK_TO")
    track.target = target
    track.track_axis, track.up_axis = "TRACK_NEGATIVE_Z", "UP_Y"
    model = _read(bpy, "render")
    np.testing.assert_allclose(_world_location(model, "Follower"), (3.0, 4.0, 0.5), atol=1e-5)
    from addon.core.camera import camera_frame
    m = camera_frame(model.camera)
    view = -m[:3, 2]                        # the camera looks down its -Z
    to_target = np.array([3.0, 12.0, -1.5]) / np.linalg.norm([3.0, 12.0, -1.5])
    np.testing.assert_allclose(view, to_target, atol=1e-5)
    # a muted constraint moves nothing
    c.mute = True
    np.testing.assert_allclose(_world_location(_read(bpy, "render"), "Follower"), (0.0, 0.0, 1.0), atol=1e-5)


def test_collection_instances_add_their_sdf_trees_where_the_instancers_are(fresh, bpy_mod):
    """A tree of two empties in a collection excluded from the view layer (the usual way to keep a
    source out of sight), instanced twice: two trees, placed by the instancers, named by them."""
    bpy = bpy_mod
    src = bpy.data.collections.new("Src")
    bpy.context.scene.collection.children.link(src)
    bpy.ops.sdf.add_primitive(kind="union", location=(0, 0, 0))
    union = bpy.context.active_object
    union.name = "Group"
    ball = _ball(bpy, "Ball", (0.5, 0, 1))
    ball.parent = union
    for o in (union, ball):
        for c in list(o.users_collection):
            c.objects.unlink(o)
        src.objects.link(o)
    src.instance_offset = (0.0, 0.0, 0.0)
    bpy.context.view_layer.layer_collection.children["Src"].exclude = True
    for name, loc in (("Left", (-3.0, 0.0, 0.0)), ("Right", (3.0, 2.0, 0.0))):
        inst = bpy.data.objects.new(name, None)
        inst.instance_type = "COLLECTION"
        inst.instance_collection = src
        inst.location = loc
        bpy.context.scene.collection.objects.link(inst)
    bpy.data.objects["Right"].rotation_euler = (0.0, 0.0, 1.5707963)
    for purpose in ("viewport", "render"):
        model = _read(bpy, purpose)
        assert _names(model) == ["Left/Group", "Right/Group"]
        assert [c.name for c in model.objects[0].children] == ["Left/Ball"]
        np.testing.assert_allclose(_world_location(model, "Left/Ball"), (-2.5, 0.0, 1.0), atol=1e-5)
        np.testing.assert_allclose(_world_location(model, "Right/Ball"), (3.0, 2.5, 1.0), atol=1e-5)
    # an edit of the source re-reads the instances
    from addon.blender.extract import SceneReader
    reader = SceneReader("viewport")
    reader.read(bpy.context.scene)
    ball.location = (1.0, 0.0, 1.0)
    bpy.context.view_layer.update()
    model = reader.read(bpy.context.scene, {"Ball"})
    np.testing.assert_allclose(_world_location(model, "Left/Ball"), (-2.0, 0.0, 1.0), atol=1e-5)
    # and the instances render: both balls in the frame
    from addon.gpu.renderer import Renderer
    r = Renderer()
    try:
        frame = r.render(model, size=(64, 36))
    finally:
        r.release()
    assert frame.hit.mean() > 0.01


def test_a_panoramic_camera_is_refused_not_traced_as_a_perspective_one(fresh, bpy_mod):
    """Issue 25, item 5: a panoramic camera was rendered as a perspective one, silently; the preview
    cannot trace one (its cones, tile lists and culling assume a pinhole or parallel projection), so
    it says so by name, in the preview and in exports."""
    bpy = bpy_mod
    from addon.core.errors import SDFError
    _ball(bpy, "Ball")
    cam = bpy.data.objects.new("Pano", bpy.data.cameras.new("Pano"))
    bpy.context.scene.collection.objects.link(cam)
    bpy.context.scene.camera = cam
    cam.data.type = "PANO"
    if hasattr(cam.data, "panorama_type"):
        cam.data.panorama_type = "EQUIRECTANGULAR"
    for purpose in ("viewport", "render"):
        with pytest.raises(SDFError) as e:
            _read(bpy, purpose)
        assert "camera 'Pano': a panoramic camera" in str(e.value) and "\n" not in str(e.value)
    if hasattr(cam.data, "panorama_type"):
        assert "Equirectangular" in str(e.value)
    cam.data.type = "PERSP"
    assert _read(bpy, "render").camera.type == "PERSP"
