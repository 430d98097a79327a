"""A Mesh node naming a Blender mesh object (issue 26, item 1): its evaluated geometry (modifiers
applied, in its own coordinates) placed by the node's empty, rendered as a distance grid; an edit
of the mesh is read again through the reader; Save Preset writes the mesh as a PLY beside the preset,
which then renders headless without Blender."""
from __future__ import annotations

import numpy as np
import pytest


def _sphere_mesh(bpy, radius=0.7):
    bpy.ops.mesh.primitive_uv_sphere_add(radius=radius, segments=48, ring_count=24, location=(5, 5, 5))
    src = bpy.context.active_object
    src.name = "Sculpt"
    return src


def test_a_mesh_node_samples_a_blender_mesh_object_placed_by_its_empty(bpy_mod, fresh, renderer, tmp_path):
    bpy = bpy_mod
    from addon.blender.extract import SceneReader, read_scene
    from addon.core import flatten
    src = _sphere_mesh(bpy)
    mod = src.modifiers.new("Subdivide", "SUBSURF")       # evaluated: the modifier applies
    mod.levels = 1
    bpy.ops.sdf.add_primitive(kind="mesh", location=(0, 0, 1))
    node = bpy.context.active_object
    node.sdf.mesh_object = src
    getattr(node.sdf, "params_mesh").resolution = 48
    bpy.context.view_layer.update()
    model = read_scene(bpy.context.scene)
    (root,) = [n for n in model.objects if n.name == node.name]
    assert root.param_dict["file"].startswith("memory:Sculpt:")
    fn = flatten.flatten(model).nodes[0]
    # the sphere's geometry in its own coordinates (radius 0.7), where the empty is (0, 0, 1)
    pts = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.69], [0.0, 0.0, 1.9]])
    d = renderer.evaluate(model, pts).astype(np.float64) * np.sqrt(3.0)
    # (0.2 above it, beyond the band and the grid's box, the field is a bound: the way to the box)
    assert d[0] < -0.05 and abs(d[1]) < 0.03 and 0.05 < d[2] <= 0.2
    assert fn.grid is not None
    # an edit of the mesh object reaches the node through the live reader
    reader = SceneReader("viewport")
    before = reader.read(bpy.context.scene)
    src.scale = (1.5, 1.5, 1.5)            # (its own coordinates: a transform of the source changes nothing)
    mod.levels = 2                          # its geometry: the node is read again
    bpy.context.view_layer.update()
    after = reader.read(bpy.context.scene, {"Sculpt"})
    file_of = lambda m: next(n for n in m.objects if n.name == node.name).param_dict["file"]
    assert file_of(after) != file_of(before) and reader.last_read == 1
    # Save Preset: the mesh beside the preset, and the preset renders without Blender
    out = tmp_path / "look.json"
    assert bpy.ops.sdf.save_preset(filepath=str(out)) == {"FINISHED"}
    ply = tmp_path / f"look_{node.name}.ply"
    assert ply.is_file()
    from addon.core import preset
    back = preset.load(out)
    assert next(n for n in back.objects if n.name == node.name).param_dict["file"] == str(ply.resolve())
    from tests.helpers import run_main
    code, _, err = run_main("render", "--preset", out, "--no-blender", "--size", "48x27", "--out", tmp_path / "r.exr")
    assert code == 0, err


def test_blenders_own_mesh_to_sdf_node_is_measured_beside_the_builders_where_it_exists(bpy_mod, fresh):
    """The builder was chosen from measurements (docs/grid_costs.md): Blender's Mesh to SDF Grid node
    is timed in the same run, and leaves nothing behind in the file."""
    from addon.blender.studies.grid_node import mesh_to_sdf_node_ms
    from addon.studies import grid_costs
    before = (len(bpy_mod.data.objects), len(bpy_mod.data.meshes), len(bpy_mod.data.node_groups))
    rows = mesh_to_sdf_node_ms(grid_costs._meshes(), (16,))
    if hasattr(bpy_mod.types, "GeometryNodeMeshToSDFGrid"):        # (every version tested has it)
        assert {r["mesh"] for r in rows} == {"rock", "sphere"} and all(r["ms"] > 0 for r in rows)
    else:
        assert rows == []
    assert (len(bpy_mod.data.objects), len(bpy_mod.data.meshes), len(bpy_mod.data.node_groups)) == before


def test_the_live_preview_rebuilds_an_edited_meshs_grid_aside_and_compiles_nothing(bpy_mod, fresh, monkeypatch):
    """The real GL thread: an edit of the mesh object is a frame with its last grid at once (the new
    grid builds on a thread of its own, held here until the test lets it finish, so the frames in
    between are the last grid's whatever the timing), then the new grid's frame; nothing compiles."""
    import threading
    import types

    from addon.blender import preview
    from addon.core import grids
    from tests.helpers import run_live_until
    bpy = bpy_mod
    src = _sphere_mesh(bpy, radius=0.5)
    bpy.ops.sdf.add_primitive(kind="mesh", location=(0, 0, 0))
    node = bpy.context.active_object
    node.sdf.mesh_object = src
    node.sdf.params_mesh.resolution = 32
    scene = bpy.context.scene
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    scene.collection.objects.link(cam)
    cam.location, cam.rotation_euler = (0, -4, 0), (1.5708, 0, 0)
    scene.camera = cam
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    scene.collection.objects.link(sun)
    sun.rotation_euler = (0.6, 0.0, 0.4)
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 48, 27, 100
    scene.sdf_preview.resolution_percentage, scene.sdf_preview.spp = 100, "1"
    bpy.context.view_layer.update()
    live = preview.LivePreview()
    saved, preview.live = preview.live, live

    def run_until(pred):
        run_live_until(live, pred)

    def covered():
        st = preview.last_stats()
        img = bpy.data.images[preview.IMAGE_NAME]
        px = np.empty(img.size[0] * img.size[1] * 4, np.float32)
        img.pixels.foreach_get(px)
        return st, px.reshape(-1, 4)
    gate = threading.Event()
    build = grids._BACKGROUND._build

    def held(*args):
        gate.wait(120)
        return build(*args)
    monkeypatch.setattr(grids._BACKGROUND, "_build", held)
    try:
        live.start()
        run_until(lambda: live.loop.shown is not None and live.loop.shown.serial == live.loop.serial)
        st0, px0 = covered()
        co = np.empty(len(src.data.vertices) * 3, np.float32)
        src.data.vertices.foreach_get("co", co)
        src.data.vertices.foreach_set("co", co * 1.6)          # the sculpt grows
        src.data.update()
        bpy.context.view_layer.update()
        preview.on_depsgraph_update(scene, types.SimpleNamespace(updates=[types.SimpleNamespace(id=src)]))
        run_until(lambda: live.loop.shown.serial == live.loop.serial)
        st1, px1 = covered()
        assert grids._BACKGROUND.busy(), "the new grid is being built aside"
        assert np.array_equal(px1, px0), "the frames while it builds show the last grid"
        gate.set()
        run_until(lambda: not grids._BACKGROUND.busy() and live.loop.shown.serial == live.loop.serial and
                  not np.array_equal(covered()[1], px0))
        st2, px2 = covered()
        assert st2["program_compiles"] == st0["program_compiles"], "a mesh edit compiled a program"
        # the grown sculpt covers more of the frame than the first (its background is the world's)
        background = px0[0]
        lit = lambda px: (np.abs(px - background).max(axis=1) > 1e-3).sum()      # noqa: E731
        assert lit(px2) > 1.5 * lit(px0)
        assert not live.error
    finally:
        gate.set()
        live.stop()
        preview.live = saved
