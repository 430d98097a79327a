"""Menus and panels, drawn from the catalog: a new node kind needs no UI code."""
from __future__ import annotations

import bpy

from ..core import catalog
from .properties import param_group_name

CATEGORY_LABELS = (("primitive", "Primitives", "MESH_UVSPHERE"), ("combine", "Combine", "MOD_BOOLEAN"),
                   ("domain", "Domain", "MOD_ARRAY"), ("modifier", "Modifiers", "MODIFIER"))


def _menu_class(category: str, label: str):
    def draw(self, context):
        for k in catalog.kinds(category):
            self.layout.operator("sdf.add_primitive", text=k.label).kind = k.name
    return type(f"VIEW3D_MT_sdf_add_{category}", (bpy.types.Menu,),
                {"bl_idname": f"VIEW3D_MT_sdf_add_{category}", "bl_label": label, "draw": draw})


CATEGORY_MENUS = [_menu_class(c, label) for c, label, _icon in CATEGORY_LABELS]


class VIEW3D_MT_sdf_add(bpy.types.Menu):
    bl_idname = "VIEW3D_MT_sdf_add"
    bl_label = "SDF"

    def draw(self, context):
        for (category, label, icon), menu in zip(CATEGORY_LABELS, CATEGORY_MENUS):
            self.layout.menu(menu.bl_idname, text=label, icon=icon)


def draw_add_menu(self, context):
    self.layout.separator()
    self.layout.menu(VIEW3D_MT_sdf_add.bl_idname, icon="META_BALL")


class OBJECT_PT_sdf_node(bpy.types.Panel):
    """The node's kind, parameters, material and (for operators) the order of its operands."""
    bl_idname = "OBJECT_PT_sdf_node"
    bl_label = "SDF Node"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "object"

    @classmethod
    def poll(cls, context):
        return context.object is not None and context.object.type == "EMPTY"

    def draw(self, context):
        obj = context.object
        layout = self.layout
        layout.use_property_split = True
        layout.prop(obj.sdf, "kind")
        if obj.sdf.kind == "NONE":
            return
        spec = catalog.get(obj.sdf.kind)
        group = getattr(obj.sdf, param_group_name(spec.name))
        col = layout.column()
        for p in spec.params:
            col.prop(group, p.name)
        label = "exact distance" if spec.exact else f"bound: {spec.weakness}"
        layout.label(text=label, icon="INFO")
        if spec.category == catalog.PRIMITIVE:
            box = layout.box()
            box.label(text="Material")
            box.prop(obj.sdf, "color")
            box.prop(obj.sdf, "roughness")
            box.prop(obj.sdf, "checker_size")
            if obj.sdf.checker_size > 0:
                box.prop(obj.sdf, "checker_color")
        else:
            box = layout.box()
            box.label(text="Operands" + (" (the first minus the others)" if "subtraction" in spec.name else ""))
            for child in sorted(obj.children, key=lambda c: (c.sdf.order, c.name)):
                row = box.row(align=True)
                row.label(text=child.name, icon="EMPTY_DATA")
                up = row.operator("sdf.move_operand", text="", icon="TRIA_UP")
                up.direction, up.name = "UP", child.name
                down = row.operator("sdf.move_operand", text="", icon="TRIA_DOWN")
                down.direction, down.name = "DOWN", child.name


class VIEW3D_PT_sdf_preview(bpy.types.Panel):
    """The N-panel: preview toggle, method and settings, the last frame's stats, presets and export."""
    bl_idname = "VIEW3D_PT_sdf_preview"
    bl_label = "SDF Preview"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "SDF"

    def draw(self, context):
        from .preview import last_stats
        s = context.scene.sdf_preview
        layout = self.layout
        row = layout.row(align=True)
        row.operator("sdf.preview_toggle", text="Stop Preview" if s.live else "Start Preview",
                     icon="PAUSE" if s.live else "PLAY", depress=s.live)
        row.operator("sdf.preview_refresh", text="", icon="FILE_REFRESH")
        col = layout.column()
        col.use_property_split = True
        col.prop(s, "method")
        if s.method == "skipping":
            col.prop(s, "head_start_mode")
            col.prop(s, "lowres_factor")
            if s.head_start_mode == "paper":
                col.prop(s, "scale_factor")
                col.prop(s, "early_eps")
        col.prop(s, "spp")
        col.prop(s, "shadows")
        col.prop(s, "ambient_occlusion")
        col.prop(s, "fog_density")
        col.prop(s, "resolution_percentage")
        stats = last_stats()
        box = layout.box()
        if stats:
            box.label(text=f"{stats['method']} {stats['width']}x{stats['height']}, {stats['spp']} spp")
            box.label(text=f"{stats['frame_ms']:.1f} ms, {stats['steps_per_pixel']:.1f} evaluations/px")
            box.label(text=f"programs compiled: {stats['program_compiles']}")
        else:
            box.label(text="No preview rendered yet")
        if s.last_error:
            err = layout.box()
            err.alert = True
            for i, line in enumerate(s.last_error.split(": ", 1)):
                err.label(text=line, icon="ERROR" if i == 0 else "NONE")
        row = layout.row(align=True)
        row.operator("sdf.load_preset", text="Load Preset", icon="IMPORT")
        row.operator("sdf.save_preset", text="Save Preset", icon="EXPORT")
        layout.operator("sdf.export_render", icon="RENDER_STILL")


CLASSES = (*CATEGORY_MENUS, VIEW3D_MT_sdf_add, OBJECT_PT_sdf_node, VIEW3D_PT_sdf_preview)


def register_menus():
    bpy.types.VIEW3D_MT_add.append(draw_add_menu)


def unregister_menus():
    bpy.types.VIEW3D_MT_add.remove(draw_add_menu)
