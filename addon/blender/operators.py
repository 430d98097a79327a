"""Operators of the contract (sdf.*). Heavy modules are imported inside execute."""
from __future__ import annotations

import bpy
from bpy.props import StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from ..core.errors import SDFError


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
            model = preset.load(self.filepath)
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


CLASSES = (SDF_OT_load_preset, SDF_OT_save_preset)


def register_menus():
    pass


def unregister_menus():
    pass
