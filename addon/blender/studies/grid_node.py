"""Blender's own Mesh to SDF Grid node (geometry nodes; the bpy 4.2 wheel has it too), timed on the
meshes the add-on's builders are measured on (studies/grid_costs.py, docs/grid_costs.md): the
measurement behind the choice of builder (core/grids.from_mesh)."""
from __future__ import annotations

import time

import bpy
import numpy as np


def mesh_to_sdf_node_ms(meshes: dict, resolutions) -> list[dict]:
    """Blender's Mesh to SDF Grid node (geometry nodes) on the same meshes: the time to evaluate
    it into a volume grid (warm, the second of two), without reading the grid back (the Python API
    has no numpy access to a grid's voxels: issue 26 measured 0.5-1.4 s with a read-back). [] where
    this Blender has no such node.

    `meshes`: name -> (vertices, triangles), as studies/grid_costs.py measures them."""
    if not hasattr(bpy.types, "GeometryNodeMeshToSDFGrid"):
        return []
    rows = []
    for name, (v, f) in meshes.items():
        me = bpy.data.meshes.new(f"grid_costs_{name}")
        me.from_pydata(v.tolist(), [], f.tolist())
        ob = bpy.data.objects.new(me.name, me)
        bpy.context.scene.collection.objects.link(ob)
        tree = bpy.data.node_groups.new(me.name, "GeometryNodeTree")
        tree.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
        tree.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
        gin, gout = tree.nodes.new("NodeGroupInput"), tree.nodes.new("NodeGroupOutput")
        m2s, store = tree.nodes.new("GeometryNodeMeshToSDFGrid"), tree.nodes.new("GeometryNodeStoreNamedGrid")
        tree.links.new(gin.outputs[0], m2s.inputs["Mesh"])
        tree.links.new(m2s.outputs[0], store.inputs["Grid"])
        tree.links.new(store.outputs[0], gout.inputs[0])
        store.inputs["Name"].default_value = "surface"
        m2s.inputs["Band Width"].default_value = 3
        ob.modifiers.new("sdf", "NODES").node_group = tree
        ext = float(np.max(v.max(axis=0) - v.min(axis=0)))
        for res in resolutions:
            for _ in range(2):
                m2s.inputs["Voxel Size"].default_value = ext / res * (1.0 + 1e-6 * _)
                t0 = time.perf_counter()
                dg = bpy.context.evaluated_depsgraph_get()
                dg.update()
                ob.evaluated_get(dg)
                ms = (time.perf_counter() - t0) * 1e3
            rows.append({"mesh": name, "resolution": res, "ms": ms, "blender": bpy.app.version_string})
        bpy.data.objects.remove(ob)
        bpy.data.meshes.remove(me)
        bpy.data.node_groups.remove(tree)
    return rows
