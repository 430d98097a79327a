"""Bake operators: the SDF tree to a mesh object with a colour attribute (replacing the last bake),
and to an OpenVDB level set loaded as a Volume object. In the interface the GL work runs on the
preview's GL thread with a progress bar (Esc cancels); in background mode it runs at once."""
from __future__ import annotations

from pathlib import Path

import bpy
from bpy.props import BoolProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from ..core.errors import SDFError
from .operators import _GLTask

BAKE_NAME = "SDF Bake"
COLOUR_ATTRIBUTE = "Col"
PROGRESS_STEPS = 100


def mesh_object(context, mesh, name: str = BAKE_NAME, replace: bool = True):
    """A mesh object from a core Mesh (vertices, faces, linear colours as a point colour attribute);
    with `replace`, the object of the last bake keeps its place and gets the new mesh."""
    import numpy as np
    data = bpy.data.meshes.new(name)
    v = np.asarray(mesh.vertices, np.float32)
    f = np.asarray(mesh.faces, np.int32)
    data.vertices.add(len(v))
    data.vertices.foreach_set("co", v.ravel())
    data.loops.add(3 * len(f))
    data.loops.foreach_set("vertex_index", f.ravel())
    data.polygons.add(len(f))
    data.polygons.foreach_set("loop_start", np.arange(0, 3 * len(f), 3, dtype=np.int32))
    data.update()
    attr = data.color_attributes.new(COLOUR_ATTRIBUTE, "FLOAT_COLOR", "POINT")
    rgba = np.ones((len(v), 4), np.float32)
    rgba[:, :3] = mesh.colors
    attr.data.foreach_set("color", rgba.ravel())
    data.color_attributes.active_color = attr
    obj = next((o for o in bpy.data.objects if o.get("sdf_bake")), None) if replace else None
    if obj is not None and obj.type == "MESH":
        old = obj.data
        obj.data = data
        if old.users == 0:
            bpy.data.meshes.remove(old)
    else:
        obj = bpy.data.objects.new(name, data)
        obj["sdf_bake"] = True
        context.scene.collection.objects.link(obj)
    return obj


def volume_object(context, path, name: str = BAKE_NAME + " Volume"):
    """Load a .vdb as a Volume object (its grids loaded, so their names can be read at once)."""
    vol = bpy.data.volumes.new(name)             # (there is no volumes.load: a Volume reads its filepath)
    vol.filepath = str(path)
    vol.grids.load()
    obj = bpy.data.objects.new(name, vol)
    context.scene.collection.objects.link(obj)
    return obj


def _model(context):
    from .preview import scene_model
    return scene_model(context.scene)


class SDF_OT_bake_mesh(_GLTask, bpy.types.Operator):
    """Bake the SDF tree to a mesh object with vertex colours from the materials (marching cubes on the
    field's narrow band, vertices projected onto the surface, sharp edges kept); replaces the last bake"""
    bl_idname = "sdf.bake_mesh"
    bl_label = "Bake SDF to Mesh"
    bl_options = {"REGISTER", "UNDO"}

    resolution: IntProperty(name="Resolution", default=128, min=8, max=2048, soft_max=512,
                            description="Voxels across the scene's largest side")
    replace: BoolProperty(name="Replace Last Bake", default=True,
                          description="Give the last bake's object the new mesh (off: add another object)")

    @classmethod
    def poll(cls, context):
        return context.scene is not None and (context.mode == "OBJECT" or bpy.app.background)

    def execute(self, context):
        from ..core import meshing
        from ..gpu.sampling import bake_mesh
        try:
            model = _model(context)
            meshing.grid_for(model, self.resolution)
        except SDFError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        if bpy.app.background:
            from .preview import _renderer
            try:
                bake = bake_mesh(model, self.resolution, _renderer())
            except SDFError as e:
                self.report({"ERROR"}, str(e))
                return {"CANCELLED"}
            return self._done(context, bake)
        from .preview import gl_worker
        res = self.resolution

        def run(renderer, task):
            return bake_mesh(model, res, renderer, progress=lambda f: setattr(task, "progress", int(f * 100)),
                             cancelled=task.cancelled.is_set)
        self.report({"INFO"}, "Baking (Esc cancels)")
        return self.wait_modal(context, gl_worker().run(run), steps=PROGRESS_STEPS)

    def finished(self, context, task):
        if task.error is not None:
            self.report({"ERROR"}, str(task.error))
            return {"CANCELLED"}
        return self._done(context, task.result)

    def _done(self, context, bake):
        obj = mesh_object(context, bake.mesh, replace=self.replace)
        st = bake.stats
        self.report({"INFO"}, f"Baked '{obj.name}': {st['vertices']} vertices, {st['faces']} faces at "
                              f"{st['resolution']} voxels across in {st['total_s']:.1f} s")
        return {"FINISHED"}


class SDF_OT_bake_volume(_GLTask, bpy.types.Operator, ExportHelper):
    """Bake the SDF tree to an OpenVDB level set (grid "surface", colours in "Cd") and load it as a
    Volume object, for Blender's own grid nodes, Cycles or any OpenVDB tool"""
    bl_idname = "sdf.bake_volume"
    bl_label = "Bake SDF to OpenVDB"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".vdb"
    filter_glob: StringProperty(default="*.vdb", options={"HIDDEN"})
    filepath: StringProperty(subtype="FILE_PATH", name="File Path", description="Where to write the .vdb")
    resolution: IntProperty(name="Resolution", default=128, min=8, max=2048, soft_max=512,
                            description="Voxels across the scene's largest side")
    load: BoolProperty(name="Load as Volume", default=True, description="Add a Volume object that reads the file")

    @classmethod
    def poll(cls, context):
        return context.scene is not None

    def execute(self, context):
        from ..core import meshing
        from ..gpu.sampling import bake_to_file
        path = Path(bpy.path.abspath(self.filepath))
        try:
            if path.suffix.lower() != ".vdb":
                raise SDFError(f"{path}: give a .vdb file")
            if not path.parent.is_dir():
                raise SDFError(f"{path}: the folder {path.parent} does not exist")
            model = _model(context)
            meshing.grid_for(model, self.resolution)
        except SDFError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self._path = path
        if bpy.app.background:
            from .preview import _renderer
            try:
                bake = bake_to_file(model, self.resolution, path, _renderer())
            except SDFError as e:
                self.report({"ERROR"}, str(e))
                return {"CANCELLED"}
            return self._done(context, bake)
        from .preview import gl_worker
        res = self.resolution

        def run(renderer, task):
            return bake_to_file(model, res, path, renderer,
                                progress=lambda f: setattr(task, "progress", int(f * 100)),
                                cancelled=task.cancelled.is_set)
        return self.wait_modal(context, gl_worker().run(run), steps=PROGRESS_STEPS)

    def finished(self, context, task):
        if task.error is not None:
            self.report({"ERROR"}, str(task.error))
            return {"CANCELLED"}
        return self._done(context, task.result)

    def _done(self, context, bake):
        if self.load:
            volume_object(context, self._path)
        self.report({"INFO"}, f"Wrote {self._path}: {bake.stats['active_voxels']} active voxels")
        return {"FINISHED"}


class VIEW3D_PT_sdf_bake(bpy.types.Panel):
    """Under the N-panel's SDF Preview: bake to a mesh or an OpenVDB level set."""
    bl_idname = "VIEW3D_PT_sdf_bake"
    bl_label = "Bake"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "SDF"
    bl_parent_id = "VIEW3D_PT_sdf_preview"

    def draw(self, context):
        col = self.layout.column(align=True)
        col.operator(SDF_OT_bake_mesh.bl_idname, icon="MESH_DATA")
        col.operator(SDF_OT_bake_volume.bl_idname, icon="VOLUME_DATA")


def draw_object_menu(self, context):
    self.layout.separator()
    self.layout.operator(SDF_OT_bake_mesh.bl_idname, icon="MESH_DATA")
    self.layout.operator(SDF_OT_bake_volume.bl_idname, icon="VOLUME_DATA")


CLASSES = (SDF_OT_bake_mesh, SDF_OT_bake_volume, VIEW3D_PT_sdf_bake)


def register_menus():
    bpy.types.VIEW3D_MT_object.append(draw_object_menu)


def unregister_menus():
    bpy.types.VIEW3D_MT_object.remove(draw_object_menu)
