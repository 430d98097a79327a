"""Baking inside Blender (issue 16): the mesh operator's object and colour attribute, the .vdb as a
Volume object, and the bake through headless Blender."""
from __future__ import annotations

import numpy as np


RED, BLUE = (0.9, 0.1, 0.05), (0.05, 0.2, 0.95)


def _sphere_and_box(bpy):
    bpy.ops.sdf.add_primitive(kind="sphere", location=(-0.7, 0, 0))
    bpy.context.active_object.sdf.color = RED
    bpy.ops.sdf.add_primitive(kind="box", location=(1.2, 0, 0))
    bpy.context.active_object.sdf.color = BLUE


def test_bake_mesh_operator_adds_then_replaces_a_coloured_mesh(fresh, bpy_mod):
    bpy = bpy_mod
    _sphere_and_box(bpy)
    assert bpy.ops.sdf.bake_mesh(resolution=32) == {"FINISHED"}
    baked = [o for o in bpy.data.objects if o.get("sdf_bake")]
    assert len(baked) == 1 and baked[0].type == "MESH"
    me = baked[0].data
    assert len(me.vertices) > 200 and len(me.polygons) > 400
    assert all(len(p.vertices) == 3 for p in me.polygons[:50])
    attr = me.color_attributes["Col"]
    assert attr.domain == "POINT" and attr.data_type == "FLOAT_COLOR"
    col = np.empty(len(me.vertices) * 4, np.float32)
    attr.data.foreach_get("color", col)
    col = col.reshape(-1, 4)[:, :3]
    co = np.empty(len(me.vertices) * 3, np.float32)
    me.vertices.foreach_get("co", co)
    left = co.reshape(-1, 3)[:, 0] < 0.2              # the sphere's side, the box's beyond
    assert np.abs(col[left] - RED).max() < 1e-3 and np.abs(col[~left] - BLUE).max() < 1e-3
    me.validate()
    n_before = len(bpy.data.objects)
    assert bpy.ops.sdf.bake_mesh(resolution=24) == {"FINISHED"}
    assert len(bpy.data.objects) == n_before                 # replaced, not added
    assert bpy.ops.sdf.bake_mesh(resolution=24, replace=False) == {"FINISHED"}
    assert len(bpy.data.objects) == n_before + 1


def test_bake_volume_operator_loads_a_volume(fresh, bpy_mod, tmp_path):
    bpy = bpy_mod
    bpy.ops.sdf.add_primitive(kind="sphere", location=(0, 0, 0))
    path = tmp_path / "sphere.vdb"
    assert bpy.ops.sdf.bake_volume(filepath=str(path), resolution=32) == {"FINISHED"}
    assert path.is_file()
    vols = [o for o in bpy.data.objects if o.type == "VOLUME"]
    assert len(vols) == 1
    grids = vols[0].data.grids
    grids.load()
    by_name = {g.name: g for g in grids}
    assert set(by_name) == {"surface", "Cd"}
    assert by_name["surface"].data_type == "FLOAT"
    assert by_name["Cd"].data_type == "VECTOR_FLOAT"


def test_a_volume_reads_the_vdb(fresh, bpy_mod, tmp_path):
    """A Volume datablock pointed at a file the mesh command wrote (no operator)."""
    from tests.helpers import run_main
    path = tmp_path / "p.vdb"
    code, _out, err = run_main("mesh", "--preset", "primitives", "--resolution", "24", "--out", path)
    assert code == 0, err
    vol = bpy_mod.data.volumes.new("p")
    vol.filepath = str(path)
    assert vol.grids.load()
    assert len(vol.grids) == 2 and vol.grids[0].name in ("surface", "Cd")


def test_bake_through_headless_blender(fresh, bpy_mod, tmp_path):
    from addon.blender.headless import bake_preset
    from addon.core import meshing
    st = bake_preset("primitives", tmp_path / "p.obj", 24)
    assert st["faces"] > 100
    lines = (tmp_path / "p.obj").read_text().splitlines()
    assert sum(l.startswith("f ") for l in lines) == st["faces"]
    assert meshing.boundary_edge_count(np.array([[int(x) for x in l.split()[1:]] for l in lines
                                                 if l.startswith("f ")])) == 0
