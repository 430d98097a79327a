"""Measures a sphere baked through Blender's Volume to Mesh (tests/blender/test_bake_bpy.py), in the
test process or, run as a script, in a process where scikit-image cannot be imported."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

CENTRE = (0.21, -0.13, 0.37)          # off the grid's symmetry on purpose
RADIUS = 0.8
COLOUR = (0.2, 0.6, 0.1)


def sphere_scene(bpy):
    bpy.ops.sdf.add_primitive(kind="sphere", location=CENTRE)
    obj = bpy.context.active_object
    obj.sdf.params_sphere.radius = RADIUS
    obj.sdf.color = COLOUR
    return obj


def temporary_leftovers(bpy) -> list[str]:
    """Whatever the Blender route could leave behind: its objects, datablocks and .vdb files."""
    left = [f"volume {v.name}" for v in bpy.data.volumes]
    left += [f"object {o.name}" for o in bpy.data.objects if "temporary" in o.name]
    left += [f"mesh {m.name}" for m in bpy.data.meshes if "temporary" in m.name]
    if bpy.app.tempdir:
        left += [str(p) for p in Path(bpy.app.tempdir).glob("sdf_bake_*")]
    return left


def measure(bpy, resolution: int) -> dict:
    """The last bake's mesh against the analytic sphere: errors in voxels of the bake's grid."""
    from addon.blender.extract import read_scene
    from addon.core import meshing
    voxel = meshing.grid_for(read_scene(bpy.context.scene, view=True), resolution).voxel
    obj = next(o for o in bpy.data.objects if o.get("sdf_bake"))
    me = obj.data
    co = np.empty(3 * len(me.vertices), np.float32)
    me.vertices.foreach_get("co", co)
    m = np.array(obj.matrix_world)
    co = co.reshape(-1, 3).astype(np.float64) @ m[:3, :3].T + m[:3, 3]
    me.calc_loop_triangles()
    tri = np.empty(3 * len(me.loop_triangles), np.int32)
    me.loop_triangles.foreach_get("vertices", tri)
    tri = tri.reshape(-1, 3).astype(np.int64)
    attr = me.color_attributes[0]
    col = np.empty(4 * len(me.vertices), np.float32)
    attr.data.foreach_get("color", col)
    col = col.reshape(-1, 4)
    radial = np.linalg.norm(co - np.array(CENTRE), axis=1) - RADIUS
    exact = 4.0 / 3.0 * math.pi * RADIUS ** 3
    return {"vertices": len(me.vertices), "polygons": len(me.polygons),
            "sides": sorted({len(p.vertices) for p in me.polygons}),
            "voxel": voxel, "vertex_error_voxels": float(np.abs(radial).max() / voxel),
            "volume_error": float(meshing.mesh_volume(co, tri) / exact - 1.0),
            "boundary_edges": meshing.boundary_edge_count(tri),
            "invalid": bool(me.validate()),
            "attribute": [attr.name, attr.domain, attr.data_type],
            "active_colour": me.color_attributes.active_color.name,
            "colour_error": float(np.abs(col[:, :3] - np.array(COLOUR)).max()),
            "alpha": [float(col[:, 3].min()), float(col[:, 3].max())],
            "baked_objects": [o.name for o in bpy.data.objects if o.get("sdf_bake")],
            "leftovers": temporary_leftovers(bpy)}


class _NoScikitImage:
    """A meta-path finder that makes scikit-image unimportable, as in the installed extension."""

    def find_spec(self, name, path=None, target=None):
        if name == "skimage" or name.startswith("skimage."):
            raise ImportError(f"No module named '{name}' (hidden by the test)")
        return None


def main(resolution: int) -> dict:
    sys.meta_path.insert(0, _NoScikitImage())
    for name in [n for n in sys.modules if n == "skimage" or n.startswith("skimage.")]:
        del sys.modules[name]
    import bpy
    from addon.blender import preview, register, unregister
    from addon.blender.bake import has_scikit_image
    from addon.blender.headless import fresh_scene
    register()
    try:
        out = {"has_scikit_image": has_scikit_image()}
        fresh_scene()
        sphere_scene(bpy)
        before = sorted(o.name for o in bpy.data.objects)
        try:                        # an error report comes back from bpy.ops as a RuntimeError
            bpy.ops.sdf.bake_mesh(resolution=resolution, method="SKIMAGE")
            out["skimage_method"] = "baked"
        except RuntimeError as e:
            out["skimage_method"] = str(e)
        out["objects_after_refusal"] = sorted(o.name for o in bpy.data.objects) == before
        out["auto"] = sorted(bpy.ops.sdf.bake_mesh(resolution=resolution))
        out.update(measure(bpy, resolution))
        out["others_untouched"] = sorted(o.name for o in bpy.data.objects if not o.get("sdf_bake")) == before
        out["skimage_loaded"] = any(n == "skimage" or n.startswith("skimage.") for n in sys.modules)
        return out
    finally:
        preview.live.worker_factory = None
        unregister()


if __name__ == "__main__":
    print("RESULT " + json.dumps(main(int(sys.argv[1]))))
