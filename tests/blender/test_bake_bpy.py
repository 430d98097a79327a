"""Baking inside Blender (issue 16): the mesh operator's object and colour attribute, the .vdb as a
Volume object, and the bake through headless Blender."""
from __future__ import annotations

import numpy as np
import pytest


RED, BLUE = (0.9, 0.1, 0.05), (0.05, 0.2, 0.95)


def _has(module: str) -> bool:
    if module == "openvdb":
        from addon.core import vdb
        try:
            vdb.openvdb()
            return True
        except Exception:
            return False
    import importlib.util
    return importlib.util.find_spec(module) is not None


# What a bake needs that some bpy builds lack: OpenVDB's Python module (for the .vdb and Blender's
# Volume to Mesh route; the bpy 4.2 wheel ships none, Blender 4.2 itself ships pyopenvdb), or
# scikit-image (the marching-cubes route; `make matrix` installs only what the extension bundles).
NO_VDB = "this bpy build ships no OpenVDB Python module (the bpy 4.2 wheel)"
needs_openvdb = pytest.mark.skipif(not _has("openvdb"), reason=NO_VDB)
needs_skimage = pytest.mark.skipif(not _has("skimage"), reason="missing: scikit-image (make venv installs it)")
needs_a_mesher = pytest.mark.skipif(not (_has("skimage") or _has("openvdb")),
                                    reason=f"neither scikit-image nor OpenVDB: {NO_VDB}, no scikit-image")


def _sphere_and_box(bpy):
    bpy.ops.sdf.add_primitive(kind="sphere", location=(-0.7, 0, 0))
    bpy.context.active_object.sdf.color = RED
    bpy.ops.sdf.add_primitive(kind="box", location=(1.2, 0, 0))
    bpy.context.active_object.sdf.color = BLUE


@needs_a_mesher
def test_bake_mesh_operator_adds_then_replaces_a_coloured_mesh(fresh, bpy_mod):
    bpy = bpy_mod
    _sphere_and_box(bpy)
    assert bpy.ops.sdf.bake_mesh(resolution=32) == {"FINISHED"}
    baked = [o for o in bpy.data.objects if o.get("sdf_bake")]
    assert len(baked) == 1 and baked[0].type == "MESH"
    me = baked[0].data
    assert len(me.vertices) > 200 and len(me.polygons) > 400
    from addon.blender.bake import has_scikit_image       # without it: Blender's Volume to Mesh (quads)
    assert all(len(p.vertices) == (3 if has_scikit_image() else 4) for p in me.polygons[:50])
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


@needs_openvdb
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


@needs_openvdb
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


@needs_skimage
def test_bake_through_headless_blender(fresh, bpy_mod, tmp_path):
    from addon.blender.headless import bake_preset
    from addon.core import meshing
    st = bake_preset("primitives", tmp_path / "p.obj", 24)
    assert st["faces"] > 100
    lines = (tmp_path / "p.obj").read_text().splitlines()
    assert sum(l.startswith("f ") for l in lines) == st["faces"]
    assert meshing.boundary_edge_count(np.array([[int(x) for x in l.split()[1:]] for l in lines
                                                 if l.startswith("f ")])) == 0


# ---- through Blender's Volume to Mesh (what the installed extension has: no scikit-image) ------

VOLMESH_RESOLUTION = 80                 # voxels across the sphere's extent (its diameter plus margins)


def _check_sphere(m):
    assert m["sides"] == [4]                                  # Blender's quads, kept
    assert m["boundary_edges"] == 0 and not m["invalid"]
    assert m["vertex_error_voxels"] < 0.05
    assert m["vertex_error_voxels"] < 1e-3          # projected (Volume to Mesh alone leaves ~1e-2 here)
    assert abs(m["volume_error"]) < 0.01
    assert m["attribute"] == ["Col", "POINT", "FLOAT_COLOR"] and m["active_colour"] == "Col"
    assert m["colour_error"] < 1e-3 and m["alpha"] == [1.0, 1.0]
    assert m["leftovers"] == []


@needs_openvdb
def test_bake_mesh_without_scikit_image_goes_through_blender(tmp_path):
    """A process where scikit-image cannot be imported, as in the installed extension: the add-on
    registers, the Marching Cubes method is refused in one line with the scene untouched, and the
    default method bakes through Blender's Volume to Mesh."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    env = dict(os.environ, PYTHONPATH=str(root) + os.pathsep + os.environ.get("PYTHONPATH", ""),
               HOME=str(tmp_path))
    run = subprocess.run([sys.executable, "-m", "tests.blender.volmesh_check", str(VOLMESH_RESOLUTION)],
                         cwd=root, env=env, capture_output=True, text=True, timeout=300)
    line = next((l for l in run.stdout.splitlines() if l.startswith("RESULT ")), None)
    assert run.returncode == 0 and line is not None, run.stdout[-2000:] + run.stderr[-4000:]
    m = json.loads(line[len("RESULT "):])
    print({k: m[k] for k in ("vertices", "vertex_error_voxels", "volume_error", "boundary_edges")})
    assert m["has_scikit_image"] is False and m["skimage_loaded"] is False
    assert "needs scikit-image" in m["skimage_method"] and "\n" not in m["skimage_method"].strip()
    assert m["objects_after_refusal"]
    assert m["auto"] == ["FINISHED"] and m["others_untouched"] and len(m["baked_objects"]) == 1
    _check_sphere(m)


@needs_openvdb
def test_bake_mesh_method_blender_with_scikit_image_present(fresh, bpy_mod):
    from tests.blender import volmesh_check as vc
    bpy = bpy_mod
    pytest.importorskip("skimage", reason="missing: scikit-image (make venv installs it)")
    vc.sphere_scene(bpy)
    before = sorted(o.name for o in bpy.data.objects)
    meshes_before = len(bpy.data.meshes)
    assert bpy.ops.sdf.bake_mesh(resolution=VOLMESH_RESOLUTION, method="BLENDER") == {"FINISHED"}
    m = vc.measure(bpy, VOLMESH_RESOLUTION)
    print({k: m[k] for k in ("vertices", "vertex_error_voxels", "volume_error", "boundary_edges")})
    _check_sphere(m)
    assert sorted(o.name for o in bpy.data.objects if not o.get("sdf_bake")) == before
    assert len(bpy.data.meshes) == meshes_before + 1
    # the scikit-image route on the same scene replaces the object's mesh (triangles), and back
    n = len(bpy.data.objects)
    assert bpy.ops.sdf.bake_mesh(resolution=32, method="SKIMAGE") == {"FINISHED"}
    assert len(bpy.data.objects) == n and len(bpy.data.meshes) == meshes_before + 1
    assert vc.measure(bpy, 32)["sides"] == [3]
    assert bpy.ops.sdf.bake_mesh(resolution=32, method="BLENDER") == {"FINISHED"}
    assert len(bpy.data.objects) == n and len(bpy.data.meshes) == meshes_before + 1
    assert bpy.ops.sdf.bake_mesh(resolution=32, method="BLENDER", replace=False) == {"FINISHED"}
    assert len(bpy.data.objects) == n + 1
    assert vc.temporary_leftovers(bpy) == []


@needs_openvdb
def test_bake_mesh_blender_method_bad_input_leaves_the_scene(fresh, bpy_mod):
    from tests.blender import volmesh_check as vc
    bpy = bpy_mod
    n_obj, n_mesh = len(bpy.data.objects), len(bpy.data.meshes)
    with pytest.raises(RuntimeError, match="empty, nothing to bake"):     # bpy.ops turns the report into this
        bpy.ops.sdf.bake_mesh(resolution=32, method="BLENDER")
    assert (len(bpy.data.objects), len(bpy.data.meshes)) == (n_obj, n_mesh)
    assert vc.temporary_leftovers(bpy) == []


def _material_links(mat):
    return {(link.from_node.bl_idname, getattr(link.from_node, "attribute_name", ""), link.from_socket.identifier,
             link.to_node.bl_idname, link.to_socket.identifier) for link in mat.node_tree.links}


@needs_a_mesher
def test_the_baked_mesh_shows_its_colours_and_lands_where_an_added_object_does(fresh, bpy_mod):
    """Issue 25, item 6: the mesh gets a material whose base colour is its colour attribute, and lands
    in the active collection, selected and active, the rest deselected."""
    bpy = bpy_mod
    _sphere_and_box(bpy)
    props = bpy.data.collections.new("Props")
    bpy.context.scene.collection.children.link(props)
    bpy.context.view_layer.active_layer_collection = bpy.context.view_layer.layer_collection.children["Props"]
    assert bpy.ops.sdf.bake_mesh(resolution=24) == {"FINISHED"}
    obj = next(o for o in bpy.data.objects if o.get("sdf_bake"))
    assert [c.name for c in obj.users_collection] == ["Props"]
    assert obj.select_get() and bpy.context.view_layer.objects.active == obj
    assert [o.name for o in bpy.context.view_layer.objects if o.select_get()] == [obj.name]
    mat = obj.data.materials[0]
    assert ("ShaderNodeAttribute", "Col", "Color", "ShaderNodeBsdfPrincipled", "Base Color") in _material_links(mat)


@needs_openvdb
def test_the_baked_volume_has_a_material_that_reads_its_level_set(fresh, bpy_mod, tmp_path):
    """A level set has no density grid, so a Volume object of it renders as nothing; the bake's
    material makes the inside (surface < 0) dense, coloured by the Cd grid."""
    bpy = bpy_mod
    bpy.ops.sdf.add_primitive(kind="sphere", location=(0, 0, 0))
    assert bpy.ops.sdf.bake_volume(filepath=str(tmp_path / "s.vdb"), resolution=24) == {"FINISHED"}
    vol = next(o for o in bpy.data.objects if o.type == "VOLUME")
    assert vol.select_get() and bpy.context.view_layer.objects.active == vol
    links = _material_links(vol.data.materials[0])
    assert ("ShaderNodeAttribute", "surface", "Fac", "ShaderNodeMath", "Value") in links
    assert ("ShaderNodeMath", "", "Value", "ShaderNodeVolumePrincipled", "Density") in links
    assert ("ShaderNodeAttribute", "Cd", "Color", "ShaderNodeVolumePrincipled", "Color") in links


def test_a_bake_of_an_unbounded_scene_says_what_it_baked():
    from addon.blender.bake import clipped_note
    assert clipped_note({"clipped": False}) == ""
    assert "endless repetition" in clipped_note({"clipped": True}) and "inside the box" in clipped_note({"clipped": True})


@needs_openvdb
def test_the_baked_volume_renders_in_cycles(fresh, bpy_mod, tmp_path):
    """The baked ball, rendered by Cycles (CPU, 24x24, 4 samples, transparent film): opaque in the
    middle through its material, nothing at the corner."""
    bpy = bpy_mod
    sc = bpy.context.scene
    bpy.ops.sdf.add_primitive(kind="sphere", location=(0, 0, 0))
    assert bpy.ops.sdf.bake_volume(filepath=str(tmp_path / "ball.vdb"), resolution=24) == {"FINISHED"}
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    sc.collection.objects.link(cam)
    cam.location, cam.rotation_euler, sc.camera = (0, -4, 0), (1.5708, 0, 0), cam
    sc.render.engine, sc.cycles.samples, sc.cycles.device = "CYCLES", 4, "CPU"
    sc.render.resolution_x = sc.render.resolution_y = 24
    sc.render.resolution_percentage, sc.render.film_transparent = 100, True
    sc.render.filepath = str(tmp_path / "ball.png")
    bpy.ops.render.render(write_still=True)
    from addon.core.imagefile import read_image
    alpha = read_image(tmp_path / "ball.png")["alpha"]
    assert alpha[12, 12] > 0.5 and alpha[0, 0] == 0.0
