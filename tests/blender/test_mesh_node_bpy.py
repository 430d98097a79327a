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
    from addon.blender.extract import SceneReader, extract_scene
    from addon.core import flatten
    src = _sphere_mesh(bpy)
    mod = src.modifiers.new("Subdivide", "SUBSURF")       # evaluated: the modifier applies
    mod.levels = 1
    bpy.ops.sdf.add_primitive(kind="mesh", location=(0, 0, 1))
    node = bpy.context.active_object
    node.sdf.mesh_object = src
    getattr(node.sdf, "params_mesh").resolution = 48
    bpy.context.view_layer.update()
    model = extract_scene(bpy.context.scene)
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
    (4.5+) is timed in the same run, and leaves nothing behind in the file."""
    from addon.blender.grid_node import mesh_to_sdf_node_ms
    from addon.eval import grid_costs
    before = (len(bpy_mod.data.objects), len(bpy_mod.data.meshes), len(bpy_mod.data.node_groups))
    rows = mesh_to_sdf_node_ms(grid_costs._meshes(), (16,))
    if bpy_mod.app.version >= (4, 5, 0):
        assert {r["mesh"] for r in rows} == {"rock", "sphere"} and all(r["ms"] > 0 for r in rows)
    else:
        assert rows == []
    assert (len(bpy_mod.data.objects), len(bpy_mod.data.meshes), len(bpy_mod.data.node_groups)) == before
