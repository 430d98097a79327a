"""Bake operators: the SDF tree to a mesh object with a colour attribute (replacing the last bake),
and to an OpenVDB level set loaded as a Volume object. In the interface the GL work runs on the
preview's GL thread with a progress bar (Esc cancels); in background mode it runs at once."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty
from bpy_extras.io_utils import ExportHelper

from ..core.errors import SDFError
from . import glthread
from .glthread import GLTask
from .operators import file_filter_property, file_path_property
from .ui import SidebarPanel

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
    set_colours(data, mesh.colors)
    return place_mesh(context, data, name, replace)


def set_colours(data, colors):
    """The bake's colour attribute: linear rgb per vertex, "Col", point domain, float, active."""
    import numpy as np
    attr = data.color_attributes.new(COLOUR_ATTRIBUTE, "FLOAT_COLOR", "POINT")
    rgba = np.ones((len(data.vertices), 4), np.float32)
    rgba[:, :3] = colors
    attr.data.foreach_set("color", rgba.ravel())
    data.color_attributes.active_color = attr


def place_mesh(context, data, name: str = BAKE_NAME, replace: bool = True):
    """With `replace`, the last bake's object gets `data` (its old mesh removed when unused); else
    (or with no earlier bake) a new object in the scene."""
    obj = next((o for o in bpy.data.objects if o.get("sdf_bake")), None) if replace else None
    if not data.materials:
        data.materials.append(bake_material())
    if obj is not None and obj.type == "MESH":
        old = obj.data
        obj.data = data
        if old.users == 0:
            bpy.data.meshes.remove(old)
    else:
        obj = bpy.data.objects.new(name, data)
        obj["sdf_bake"] = True
        _active_collection(context).objects.link(obj)
    _select_only(context, obj)
    return obj


def _active_collection(context):
    """Where Blender adds new objects: the active collection of the view layer (the scene's own
    collection when there is none)."""
    lc = getattr(context.view_layer, "active_layer_collection", None) if context.view_layer else None
    return lc.collection if lc is not None else context.scene.collection


def _select_only(context, obj) -> None:
    """A new or rebaked object is selected and active, the rest deselected, as an added object is."""
    vl = context.view_layer
    if vl is None:
        return
    if obj.name not in vl.objects:
        vl.update()                          # (a view layer's objects follow a new link once synced)
        if obj.name not in vl.objects:
            return
    for o in vl.objects:
        if o.select_get():
            o.select_set(False)
    obj.select_set(True)
    vl.objects.active = obj


BAKE_MATERIAL = "SDF Bake"
VOLUME_MATERIAL = "SDF Bake Volume"


def _material(name: str):
    """(the material of that name, True when it was made now with its node tree), made once."""
    mat = bpy.data.materials.get(name)
    if mat is not None:
        return mat, False
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:               # (materials have nodes from 5.0; use_nodes goes in 6.0)
        mat.use_nodes = True
    return mat, True


def bake_material():
    """The bake's mesh material: its colour attribute ("Col") as the base colour, so the colours
    show in Material Preview and renders (made once, shared by every bake)."""
    mat, made = _material(BAKE_MATERIAL)
    if not made:
        return mat
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = next(n for n in nodes if n.type == "BSDF_PRINCIPLED")
    attr = nodes.new("ShaderNodeAttribute")
    attr.attribute_name = COLOUR_ATTRIBUTE
    attr.location = (bsdf.location.x - 300, bsdf.location.y)
    links.new(attr.outputs["Color"], bsdf.inputs["Base Color"])
    return mat


def volume_material():
    """The baked volume's material: solid (density 1) where the level set "surface" is negative,
    coloured by the "Cd" grid: without it a level set renders as nothing (no density grid)."""
    mat, made = _material(VOLUME_MATERIAL)
    if not made:
        return mat
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    for n in list(nodes):
        if n.type != "OUTPUT_MATERIAL":
            nodes.remove(n)
    out = next(n for n in nodes if n.type == "OUTPUT_MATERIAL")
    vol = nodes.new("ShaderNodeVolumePrincipled")
    surface = nodes.new("ShaderNodeAttribute")
    surface.attribute_name = "surface"
    inside = nodes.new("ShaderNodeMath")
    inside.operation = "LESS_THAN"
    inside.inputs[1].default_value = 0.0
    colour = nodes.new("ShaderNodeAttribute")
    colour.attribute_name = "Cd"
    links.new(surface.outputs["Fac"], inside.inputs[0])
    links.new(inside.outputs["Value"], vol.inputs["Density"])
    links.new(colour.outputs["Color"], vol.inputs["Color"])
    links.new(vol.outputs["Volume"], out.inputs["Volume"])
    return mat


# ---- through Blender's Volume to Mesh --------------------------------------------------------

def has_scikit_image() -> bool:
    try:
        import skimage.measure  # noqa: F401
    except ImportError:
        return False
    return True


def temporary_vdb() -> Path:
    """A fresh file name in Blender's session temp folder (removed at exit by Blender too)."""
    fd, name = tempfile.mkstemp(prefix="sdf_bake_", suffix=".vdb", dir=bpy.app.tempdir or None)
    os.close(fd)
    return Path(name)


def blender_volume_to_mesh(context, path, name: str = BAKE_NAME):
    """The level set "surface" of the .vdb at `path` as a new mesh datablock, through a temporary
    Volume object and a temporary mesh object with a Volume to Mesh modifier (threshold 0, the
    grid's own voxels, no adaptivity), evaluated once. Blender meshes a level-set grid with its
    inside negative (values below the threshold are inside), so the level set is used as is.
    The temporary objects, their datablocks and the file are gone on return, whatever happens."""
    from ..core.vdb import SURFACE_GRID
    from ..core.meshing import BakeError
    tmp = name + " (temporary)"
    vol = bpy.data.volumes.new(tmp)
    host_data = bpy.data.meshes.new(tmp)
    vobj = host = None
    try:
        vol.filepath = str(path)
        if not vol.grids.load() or SURFACE_GRID not in [g.name for g in vol.grids]:
            raise BakeError(f"Blender could not read the grid '{SURFACE_GRID}' of the baked level set {path}")
        vobj = bpy.data.objects.new(tmp, vol)
        host = bpy.data.objects.new(tmp, host_data)
        context.scene.collection.objects.link(vobj)
        context.scene.collection.objects.link(host)
        mod = host.modifiers.new("Volume to Mesh", "VOLUME_TO_MESH")
        mod.object = vobj
        mod.grid_name = SURFACE_GRID
        mod.threshold = 0.0
        mod.resolution_mode = "GRID"
        mod.adaptivity = 0.0
        mod.use_smooth_shade = True
        depsgraph = context.evaluated_depsgraph_get()
        data = bpy.data.meshes.new_from_object(host.evaluated_get(depsgraph))
        data.name = name
        return data
    finally:
        for obj in (host, vobj):
            if obj is not None:
                bpy.data.objects.remove(obj)
        bpy.data.meshes.remove(host_data)
        bpy.data.volumes.remove(vol)
        Path(path).unlink(missing_ok=True)


def mesh_arrays(data):
    """(vertices (V, 3), triangles (T, 3)) of a mesh datablock, float64 / int64."""
    import numpy as np
    co = np.empty(3 * len(data.vertices), np.float32)
    data.vertices.foreach_get("co", co)
    data.calc_loop_triangles()
    tri = np.empty(3 * len(data.loop_triangles), np.int32)
    data.loop_triangles.foreach_get("vertices", tri)
    return co.reshape(-1, 3).astype(np.float64), tri.reshape(-1, 3).astype(np.int64)


def volume_object(context, path, name: str = BAKE_NAME + " Volume"):
    """Load a .vdb as a Volume object (its grids loaded, so their names can be read at once)."""
    vol = bpy.data.volumes.new(name)             # (there is no volumes.load: a Volume reads its filepath)
    vol.filepath = str(path)
    vol.grids.load()
    vol.materials.append(volume_material())
    obj = bpy.data.objects.new(name, vol)
    _active_collection(context).objects.link(obj)
    _select_only(context, obj)
    return obj


def clipped_note(stats) -> str:
    """What the report adds when part of the scene is unbounded (a ground plane, an endless repetition)."""
    return ("; the unbounded parts (a ground plane, an endless repetition) are baked only inside the box around "
            "the bounded ones: a slab of the plane, the repetition's cells in the box") if stats.get("clipped") else ""


def _model(context):
    from .extract import read_scene
    return read_scene(context.scene, view=True)


METHODS = (
    ("AUTO", "Automatic", "scikit-image's marching cubes where it is installed, else Blender's Volume to Mesh"),
    ("SKIMAGE", "Marching Cubes (scikit-image)", "scikit-image's marching cubes on the sampled narrow band "
                                                  "(needs scikit-image, which the extension does not bundle)"),
    ("BLENDER", "Blender Volume to Mesh", "The level set baked to a temporary OpenVDB file and meshed by "
                                          "Blender's Volume to Mesh modifier"),
)


class SDF_OT_bake_mesh(GLTask, bpy.types.Operator):
    """Bake the SDF tree to a mesh object with vertex colours from the materials (marching cubes, or
    Blender's Volume to Mesh on the baked level set; vertices projected onto the surface, sharp edges
    kept); replaces the last bake"""
    bl_idname = "sdf.bake_mesh"
    bl_label = "Bake SDF to Mesh"
    bl_options = {"REGISTER", "UNDO"}

    resolution: IntProperty(name="Resolution", default=128, min=8, max=2048, soft_max=512,
                            description="Voxels across the scene's largest side")
    replace: BoolProperty(name="Replace Last Bake", default=True,
                          description="Give the last bake's object the new mesh (off: add another object)")
    method: EnumProperty(name="Method", items=METHODS, default="AUTO",
                         description="What turns the sampled field into polygons")

    _stage = None
    _grid = None
    _t0 = 0.0

    @classmethod
    def poll(cls, context):
        return context.scene is not None and (context.mode == "OBJECT" or bpy.app.background)

    def execute(self, context):
        import time
        from ..core import meshing
        try:
            model = _model(context)
            meshing.grid_for(model, self.resolution)
            blender = self.method == "BLENDER" or (self.method == "AUTO" and not has_scikit_image())
            if self.method == "SKIMAGE" and not has_scikit_image():
                raise SDFError("Marching Cubes needs scikit-image, which is not installed here: "
                               "choose the method Blender Volume to Mesh")
        except SDFError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self._model, self._t0 = model, time.perf_counter()
        if bpy.app.background:
            return self._background(context, model, blender)
        from .preview import gl_worker
        res = self.resolution
        self.report({"INFO"}, "Baking (Esc cancels)")
        if not blender:
            from ..gpu.sampling import bake_mesh
            self._stage = "mesh"

            def run(renderer, task):
                return bake_mesh(model, res, renderer, progress=_progress(task, 0.0, 1.0),
                                 cancelled=task.cancelled.is_set)
            return self.wait_modal(context, gl_worker().run(run), steps=PROGRESS_STEPS)
        from ..gpu.sampling import bake_to_file
        path = self._path = temporary_vdb()
        self._stage = "volume"

        def run_volume(renderer, task):
            return bake_to_file(model, res, path, renderer, progress=_progress(task, 0.0, 0.8),
                                cancelled=task.cancelled.is_set)
        return self.wait_modal(context, gl_worker().run(run_volume), steps=PROGRESS_STEPS)

    def _background(self, context, model, blender):
        from ..gpu.sampling import bake_mesh, bake_to_file, surface_mesh
        try:
            renderer = glthread.renderer()
            if not blender:
                return self._done(context, bake_mesh(model, self.resolution, renderer).mesh)
            path = temporary_vdb()
            try:
                grid = bake_to_file(model, self.resolution, path, renderer).grid
            except BaseException:
                path.unlink(missing_ok=True)
                raise
            data = blender_volume_to_mesh(context, path)
            try:
                verts, tris = self._arrays(data, model)
                mesh = surface_mesh(model, grid, verts, tris, renderer, snap_half_voxel=True)
            except BaseException:
                bpy.data.meshes.remove(data)
                raise
            return self._done_blender(context, data, mesh)
        except SDFError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}

    def _arrays(self, data, model):
        from ..core.meshing import BakeError
        verts, tris = mesh_arrays(data)
        if not len(tris):
            raise BakeError(f"scene '{model.name}': no surface at {self.resolution} voxels across (is "
                            f"everything smaller than a voxel?)")
        return verts, tris

    def finished(self, context, task):
        if task.error is not None:
            if self._stage == "volume":
                self._path.unlink(missing_ok=True)
            if self._stage == "surface":
                bpy.data.meshes.remove(self._data)
            self.report({"ERROR"}, str(task.error))
            return {"CANCELLED"}
        if self._stage == "mesh":
            return self._done(context, task.result.mesh)
        if self._stage == "surface":
            return self._done_blender(context, self._data, task.result)
        # the level set is on disk: Blender meshes it here (the main thread), the GL thread projects
        from ..gpu.sampling import surface_mesh
        from .preview import gl_worker
        try:
            data = blender_volume_to_mesh(context, self._path)
        except SDFError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        try:
            verts, tris = self._arrays(data, self._model)
        except SDFError as e:
            bpy.data.meshes.remove(data)
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self._data, self._stage = data, "surface"
        model, grid = self._model, task.result.grid

        def run(renderer, task):
            return surface_mesh(model, grid, verts, tris, renderer, progress=_progress(task, 0.8, 1.0),
                                cancelled=task.cancelled.is_set, snap_half_voxel=True)
        task = gl_worker().run(run)
        task.progress = int(0.8 * PROGRESS_STEPS)
        return self.wait_modal_again(context, task)

    def _done_blender(self, context, data, mesh):
        import time
        data.vertices.foreach_set("co", mesh.vertices.astype("float32").ravel())
        data.update()
        set_colours(data, mesh.colors)
        mesh.stats["faces"] = len(data.polygons)
        mesh.stats["total_s"] = time.perf_counter() - self._t0
        return self._done(context, mesh, place_mesh(context, data, replace=self.replace), "Blender Volume to Mesh")

    def _done(self, context, mesh, obj=None, how="marching cubes"):
        if obj is None:
            obj = mesh_object(context, mesh, replace=self.replace)
        st = mesh.stats
        self.report({"INFO"}, f"Baked '{obj.name}' ({how}): {st['vertices']} vertices, {st['faces']} faces at "
                              f"{st['resolution']} voxels across in {st.get('total_s', 0.0):.1f} s{clipped_note(st)}")
        return {"FINISHED"}


def _progress(task, lo: float, hi: float):
    return lambda f: setattr(task, "progress", int((lo + (hi - lo) * f) * PROGRESS_STEPS))


class SDF_OT_bake_volume(GLTask, bpy.types.Operator, ExportHelper):
    """Bake the SDF tree to an OpenVDB level set (grid "surface", colours in "Cd") and load it as a
    Volume object, for Blender's own grid nodes, Cycles or any OpenVDB tool"""
    bl_idname = "sdf.bake_volume"
    bl_label = "Bake SDF to OpenVDB"
    bl_options = {"REGISTER", "UNDO"}
    # (the file browser's settings, as each operator that takes a file declares them: Blender reads them per class)
    filename_ext = ".vdb"
    filter_glob: file_filter_property("*.vdb")
    filepath: file_path_property("Where to write the .vdb")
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
            try:
                bake = bake_to_file(model, self.resolution, path, glthread.renderer())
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
        self.report({"INFO"}, f"Wrote {self._path}: {bake.stats['active_voxels']} active voxels"
                              f"{clipped_note(bake.stats)}")
        return {"FINISHED"}


class VIEW3D_PT_sdf_bake(SidebarPanel, bpy.types.Panel):
    """Under the N-panel's SDF Preview: bake to a mesh or an OpenVDB level set."""
    bl_idname = "VIEW3D_PT_sdf_bake"
    bl_label = "Bake"
    bl_space_type = "VIEW_3D"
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
