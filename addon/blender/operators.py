"""Operators of the contract (sdf.*). Heavy modules are imported inside execute."""
from __future__ import annotations

import bpy
from bpy.props import BoolProperty, EnumProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from ..core import catalog
from ..core.errors import SDFError


def _kind_items(self, context):
    return [(k.name, k.label, k.description) for k in catalog.kinds()]


def is_operator_object(obj) -> bool:
    return (obj is not None and obj.type == "EMPTY" and obj.sdf.kind != "NONE"
            and catalog.get(obj.sdf.kind).category != catalog.PRIMITIVE)


class SDF_OT_add_primitive(bpy.types.Operator):
    """Add an SDF node (a primitive or an operator) as an empty at the 3D cursor; with an operator
    selected, the new node becomes its last operand"""
    bl_idname = "sdf.add_primitive"
    bl_label = "Add SDF Node"
    bl_options = {"REGISTER", "UNDO"}

    kind: EnumProperty(name="Kind", items=[(k.name, k.label, k.description) for k in catalog.kinds()])

    def execute(self, context):
        from .build import new_sdf_empty
        spec = catalog.get(self.kind)
        parent = context.active_object
        if not (is_operator_object(parent) and parent.select_get()):
            parent = None
        coll = parent.users_collection[0] if parent is not None else context.collection
        obj = new_sdf_empty(spec.label, spec.name, collection=coll)
        obj.location = context.scene.cursor.location
        if parent is not None:
            obj.parent = parent
            obj.matrix_parent_inverse = parent.matrix_world.inverted()
            siblings = [c.sdf.order for c in parent.children if c is not obj]
            obj.sdf.order = max(siblings, default=-1) + 1
        for o in context.selected_objects:
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        return {"FINISHED"}


class SDF_OT_move_operand(bpy.types.Operator):
    """Move the active node earlier or later among its operator's operands (for a subtraction the
    first operand is the one the others are cut from)"""
    bl_idname = "sdf.move_operand"
    bl_label = "Move Operand"
    bl_options = {"REGISTER", "UNDO"}

    direction: EnumProperty(items=[("UP", "Up", "Earlier"), ("DOWN", "Down", "Later")])
    name: StringProperty(description="The operand to move (default: the active object)")

    def execute(self, context):
        obj = bpy.data.objects.get(self.name) if self.name else context.active_object
        if obj is None or obj.parent is None or not is_operator_object(obj.parent):
            self.report({"ERROR"}, "The node to move must be an operand of an SDF operator")
            return {"CANCELLED"}
        ordered = sorted(obj.parent.children, key=lambda c: (c.sdf.order, c.name))
        i = ordered.index(obj)
        j = i - 1 if self.direction == "UP" else i + 1
        if 0 <= j < len(ordered):
            ordered[i], ordered[j] = ordered[j], ordered[i]
        for k, c in enumerate(ordered):
            c.sdf.order = k
        return {"FINISHED"}


class SDF_OT_load_preset(bpy.types.Operator, ImportHelper):
    """Load an SDF preset (JSON) into the scene as empties, with its camera, lights and world"""
    bl_idname = "sdf.load_preset"
    bl_label = "Load SDF Preset"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})
    filepath: StringProperty(subtype="FILE_PATH")

    def execute(self, context):
        from ..core import preset
        from .build import build_scene
        try:
            model = preset.load(self.filepath)       # validated in full before anything is created
            build_scene(model, context.scene)
        except SDFError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Loaded preset '{model.name}': {model.node_count} nodes")
        return {"FINISHED"}


class SDF_OT_save_preset(bpy.types.Operator, ExportHelper):
    """Save the scene's SDF nodes, camera, lights and world as a preset (JSON)"""
    bl_idname = "sdf.save_preset"
    bl_label = "Save SDF Preset"
    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})
    filepath: StringProperty(subtype="FILE_PATH")

    def execute(self, context):
        from ..core import preset
        from .extract import extract_scene
        try:
            model = extract_scene(context.scene)
            preset.save(model, self.filepath)
        except SDFError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"Saved {model.node_count} nodes to {self.filepath}")
        return {"FINISHED"}


def _report_frame(op, stats):
    op.report({"INFO"}, f"SDF preview {stats['width']}x{stats['height']} ({stats['method']}): "
                        f"{stats['frame_ms']:.0f} ms, {stats['steps_per_pixel']:.1f} evaluations/px")


class SDF_OT_preview_toggle(bpy.types.Operator):
    """Turn the live SDF preview on or off; it is shown in an Image Editor as "SDF Preview\""""
    bl_idname = "sdf.preview_toggle"
    bl_label = "Toggle SDF Preview"

    def execute(self, context):
        from . import preview
        scene = context.scene
        if bpy.app.background:
            # no interface and no running timers: render now, at the scene's resolution
            scene.sdf_preview.live = not scene.sdf_preview.live
            if not scene.sdf_preview.live:
                return {"FINISHED"}
            try:
                _report_frame(self, preview.render_now(scene))
            except SDFError as e:
                self.report({"ERROR"}, str(e))
                return {"CANCELLED"}
            return {"FINISHED"}
        if scene.sdf_preview.live:
            preview.stop_live(scene)
            return {"FINISHED"}
        w, h = preview.preview_size(scene)
        preview.preview_image(w, h)
        preview.show_in_image_editor(context)
        preview.start_live(scene)
        return {"FINISHED"}


class SDF_OT_preview_refresh(bpy.types.Operator):
    """Render the SDF preview again now"""
    bl_idname = "sdf.preview_refresh"
    bl_label = "Refresh SDF Preview"

    def execute(self, context):
        from . import preview
        scene = context.scene
        if bpy.app.background or not scene.sdf_preview.live:
            try:
                _report_frame(self, preview.render_now(scene))
            except SDFError as e:
                self.report({"ERROR"}, str(e))
                return {"CANCELLED"}
            return {"FINISHED"}
        preview.live.mark_dirty()
        return {"FINISHED"}


class SDF_OT_export_render(bpy.types.Operator, ExportHelper):
    """Render the SDF scene with the preview's settings and write EXR (R G B A Z steps) or PNG; with
    Compare, also the ground truth, a FLIP error map and a metrics JSON beside it"""
    bl_idname = "sdf.export_render"
    bl_label = "Export SDF Render"
    filename_ext = ".exr"
    filter_glob: StringProperty(default="*.exr;*.png", options={"HIDDEN"})
    filepath: StringProperty(subtype="FILE_PATH")
    compare: BoolProperty(name="Compare with Ground Truth", default=False,
                          description="Also write the sphere-traced ground truth, a FLIP error map and metrics")

    def execute(self, context):
        from .export import export_render
        wm = context.window_manager
        steps = 4 if self.compare else 1
        wm.progress_begin(0, steps)
        try:
            written = export_render(context.scene, self.filepath, compare=self.compare,
                                    progress=lambda i: wm.progress_update(i))
        except SDFError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        finally:
            wm.progress_end()
        self.report({"INFO"}, "Wrote " + ", ".join(str(p) for p in written))
        return {"FINISHED"}


CLASSES = (SDF_OT_add_primitive, SDF_OT_move_operand, SDF_OT_load_preset, SDF_OT_save_preset,
           SDF_OT_preview_toggle, SDF_OT_preview_refresh, SDF_OT_export_render)
