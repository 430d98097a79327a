"""Menus and panels, drawn from the catalog: a new node kind needs no UI code."""
from __future__ import annotations

import bpy

from ..core import catalog
from .properties import PANEL_VALUES, param_group_name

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
        if spec.takes_mesh_object:
            col.prop(obj.sdf, "mesh_object")         # in place of the file, when set
        if spec.custom is not None:
            col.prop(obj.sdf, "text_block")          # in place of the file, when set
            _draw_custom(col, obj, spec, group)
        else:
            for p in spec.params:
                col.prop(group, p.name)
        _draw_node_rest(layout, context, obj, spec)


def _draw_node_rest(layout, context, obj, spec) -> None:
    """The node panel below the values: what kind of field it is, the material or the operands."""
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
        box.label(text=f"Operands ({len(obj.children)})" + (": the first minus the others" if spec.cuts else ""))
        row = box.row()
        row.template_list(SDF_UL_operands.bl_idname, "", bpy.data, "objects", context.window_manager,
                          "sdf_operand_index", rows=5)
        buttons = row.column(align=True)
        chosen = _chosen_operand(context, obj)
        for direction, icon in (("UP", "TRIA_UP"), ("DOWN", "TRIA_DOWN")):
            sub = buttons.row()
            sub.enabled = chosen is not None
            op = sub.operator("sdf.move_operand", text="", icon=icon)
            op.direction, op.name = direction, chosen.name if chosen is not None else ""


def operand_order(parent) -> list:
    """An operator's operands in the order they are listed (Operand Order, then name)."""
    from .extract import operand_key
    return sorted(parent.children, key=operand_key)


def _draw_custom(col, obj, spec, group) -> None:
    """A custom node's values under its function's own names (the unused slots hidden); a code that
    does not parse says why in place of them."""
    from ..core import customglsl
    from .extract import custom_function
    for p in spec.params:
        if p.name in customglsl.RESERVED:        # (the node's own: its file, bound and box)
            col.prop(group, p.name)
    try:
        fn = custom_function(obj)
    except Exception as e:                    # (SDFError: the line that says what to fix)
        draw_error(col, bpy.context, str(e))
        return
    for name, slot in fn.aliases.items():
        col.prop(group, slot, text=name.replace("_", " ").title())
    col.operator("sdf.custom_defaults")


class SDF_UL_operands(bpy.types.UIList):
    """The operands of the SDF operator shown, in their order, with Blender's filter by name and its
    scrolling: an operator of hundreds of operands is a list, not a row per operand."""
    bl_idname = "SDF_UL_operands"

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0, flt_flag=0):
        kind = item.sdf.kind if getattr(item, "sdf", None) is not None else "NONE"
        row = layout.row(align=True)
        row.label(text=item.name, icon="EMPTY_DATA" if kind != "NONE" else "OBJECT_DATA")
        row.label(text=catalog.get(kind).label if kind != "NONE" else "not an SDF node")

    def filter_items(self, context, data, propname):
        return operand_filter(getattr(data, propname), context.object, self.filter_name, self.bitflag_filter_item,
                              self.use_filter_invert)


def operand_filter(objects, parent, name_filter: str, flag: int, invert: bool = False):
    """A UIList's (flags, order) over `objects`: the children of `parent` that match the name filter
    (Blender's fnmatch-style pattern, as its own lists take it), in operand order first."""
    import fnmatch
    pattern = f"*{name_filter}*" if name_filter and not any(ch in name_filter for ch in "*?[") else name_filter
    flags = []
    for o in objects:
        keep = o.parent is not None and parent is not None and o.parent == parent
        if keep and pattern:
            keep = fnmatch.fnmatchcase(o.name.lower(), pattern.lower()) != invert
        flags.append(flag if keep else 0)
    ordered = {o.name: i for i, o in enumerate(operand_order(parent))} if parent is not None else {}
    keys = sorted(range(len(objects)), key=lambda i: (0, ordered[objects[i].name]) if objects[i].name in ordered
                  else (1, i))
    order = [0] * len(objects)
    for new, old in enumerate(keys):
        order[old] = new
    return flags, order


def _chosen_operand(context, parent):
    """The operand list's selected row, when it is an operand of `parent`."""
    i = context.window_manager.sdf_operand_index
    objects = bpy.data.objects
    if 0 <= i < len(objects) and objects[i].parent == parent:
        return objects[i]
    return None


def wrapped_lines(text: str, width_px: float) -> list[str]:
    """The text in lines that fit a panel `width_px` wide (about 7 pixels a character at 1x)."""
    import textwrap
    scale = getattr(getattr(bpy.context, "preferences", None), "system", None)
    ui_scale = getattr(scale, "ui_scale", 1.0) or 1.0
    chars = max(16, int(width_px / (7.0 * ui_scale)))
    out = []
    for para in text.splitlines() or [""]:
        out.extend(textwrap.wrap(para, chars, break_long_words=True, break_on_hyphens=False) or [""])
    return out


def _region_width(context) -> float:
    region = getattr(context, "region", None)
    return float(getattr(region, "width", 0) or 300)


def draw_wrapped(layout, context, text: str, icon: str) -> None:
    """The text as lines that fit the region, the first with the icon, the others indented alike."""
    for i, line in enumerate(wrapped_lines(text, _region_width(context) - 40)):
        layout.label(text=line, icon=icon if i == 0 else "BLANK1")


def draw_error(layout, context, message: str) -> None:
    """A failure as wrapped lines in a red box, the first with the error icon."""
    box = layout.box()
    box.alert = True
    draw_wrapped(box.column(align=True), context, message, "ERROR")


def draw_toggle(layout) -> None:
    """Start / Stop Preview and Refresh."""
    from .preview import is_live
    on = is_live()
    row = layout.row(align=True)
    row.operator("sdf.preview_toggle", text="Stop Preview" if on else "Start Preview",
                 icon="PAUSE" if on else "PLAY", depress=on)
    row.operator("sdf.preview_refresh", text="", icon="FILE_REFRESH")


def draw_viewport_toggle(layout, context) -> None:
    """The 3D viewport's own toggle (its N-panel), and its last error."""
    from . import viewport
    space = getattr(context, "space_data", None)
    if space is None or getattr(space, "type", "") != "VIEW_3D":
        return
    on = viewport.is_on(space)
    layout.operator("sdf.viewport_preview_toggle", text="Stop Drawing in This Viewport" if on
                    else "Draw in This Viewport", icon="VIEW3D", depress=on)
    message = viewport.last_error(space) if on else ""
    if message:
        draw_error(layout, context, message)


# the N-panel's settings, in the order an artist reaches for them
ARTIST_SETTINGS = tuple(PANEL_VALUES)


#: the Advanced sub-panel's tracer rows, in order; a method-specific one shows only while the method
#: reads it with the panel's values (gpu/methods.CATALOG: a head start's knobs for skipping, the
#: inflation and early epsilon only in its paper mode)
TRACER_ROWS = ("head_start_mode", "lowres_factor", "scale_factor", "early_eps", "cull", "bounds")


def advanced_settings(s) -> list[str]:
    """The Advanced sub-panel's settings for the current method."""
    from dataclasses import replace

    from ..gpu import methods
    from ..gpu.settings import method_defaults
    from .properties import PANEL_SETTINGS
    method = methods.entry(s.method)
    reads = method.reads_for(replace(method_defaults(s.method),
                                     **{setting: getattr(s, prop) for prop, setting in PANEL_SETTINGS.items()}))
    return ["method"] + [prop for prop in TRACER_ROWS
                         if PANEL_SETTINGS[prop] not in methods.SPECIFIC or PANEL_SETTINGS[prop] in reads]


def trouble_lines(stats: dict) -> list[str]:
    """What in the last frame an artist can act on: NaN pixels, rays that ran out of steps or of the
    driver's loop budget."""
    px = max(1, int(stats.get("width", 1)) * int(stats.get("height", 1)))
    out = []
    if stats.get("nan_pixels"):
        out.append(f"{stats['nan_pixels']} pixels are not numbers (NaN)")
    limited = int(stats.get("step_limit_samples", 0))
    if limited:
        out.append(f"{100.0 * limited / px / max(1, int(stats.get('spp', 1))):.2f} % of the rays ran out of steps")
    if stats.get("capped_pixels"):
        out.append(f"{stats['capped_pixels']} pixels stopped at the driver's loop budget")
    return out


def draw_status(layout, context) -> None:
    """The last frame (method, size, samples, time, evaluations), the device, and the error if any:
    shared by the 3D view's N-panel and the Image Editor's sidebar."""
    from .preview import is_live, last_stats, live
    from .prefs import is_software
    stats = last_stats()
    box = layout.box()
    compiling = live.compiling if is_live() else ""
    if compiling:
        import time
        since = getattr(live.worker.renderer, "compiling_since", 0.0) if live.worker is not None else 0.0
        seconds = f" ({time.perf_counter() - since:.0f} s)" if since else ""
        draw_wrapped(box, context, f"Compiling the shaders for new shapes{seconds}: the last image stays until "
                                   "the new one is ready", "TIME")
    if stats:
        samples = stats.get("accumulated_samples", stats.get("spp", 1))
        box.label(text=f"{stats['method']} {stats['width']}x{stats['height']}, {samples} spp")
        box.label(text=f"{stats['frame_ms']:.1f} ms, {stats['steps_per_pixel']:.1f} evaluations/px")
        box.label(text=f"programs compiled: {stats['program_compiles']}")
        for line in trouble_lines(stats):
            row = box.row()
            row.alert = True
            row.label(text=line, icon="ERROR")
    else:
        box.label(text="No preview rendered yet")
    device = live.device or (stats or {}).get("device", "")
    if device:
        draw_wrapped(box, context, f"Device: {device}", "DESKTOP")
        if is_software(device):
            warn = box.column(align=True)
            warn.alert = True
            draw_wrapped(warn, context, "A CPU (software) driver renders the preview: it is far slower than a "
                                        "GPU. Choose the GPU in the add-on's preferences.", "ERROR")
    message = live.error if is_live() and live.error else context.scene.sdf_preview.last_error
    if message:
        draw_error(layout, context, message)


class VIEW3D_MT_sdf_presets(bpy.types.Menu):
    """The presets that come with the add-on"""
    bl_idname = "VIEW3D_MT_sdf_presets"
    bl_label = "Load Preset"

    def draw(self, context):
        from ..core.preset import PRESET_DIR
        layout = self.layout
        for path in sorted(PRESET_DIR.glob("*.json")):
            op = layout.operator("sdf.load_bundled_preset", text=path.stem.replace("_", " ").title())
            op.preset = path.stem
        layout.separator()
        layout.operator("sdf.load_preset", text="From File...", icon="FILEBROWSER")


class SidebarPanel:
    """The SDF tab of a sidebar (the 3D view's N-panel, the Image Editor's): one label and tab for
    every panel in it (a sub-panel, bake.py's among them, names its own label)."""
    bl_label = "SDF Preview"
    bl_region_type = "UI"
    bl_category = "SDF"


class VIEW3D_PT_sdf_preview(SidebarPanel, bpy.types.Panel):
    """The N-panel: preview toggle, method and settings, the last frame's stats, presets and export."""
    bl_idname = "VIEW3D_PT_sdf_preview"
    bl_space_type = "VIEW_3D"

    def draw(self, context):
        s = context.scene.sdf_preview
        layout = self.layout
        draw_toggle(layout)
        draw_viewport_toggle(layout, context)
        col = layout.column()
        col.use_property_split = True
        # what an artist sets first; the tracer's own knobs are in the Advanced sub-panel
        for prop in ARTIST_SETTINGS:
            col.prop(s, prop)
        draw_status(layout, context)
        row = layout.row(align=True)
        row.menu(VIEW3D_MT_sdf_presets.bl_idname, text="Load Preset", icon="IMPORT")
        row.operator("sdf.save_preset", text="Save Preset", icon="EXPORT")
        layout.operator("sdf.export_render", icon="RENDER_STILL")
        layout.operator("sdf.render_frames", icon="RENDER_ANIMATION")


class VIEW3D_PT_sdf_preview_advanced(SidebarPanel, bpy.types.Panel):
    """The tracer's method and its knobs (the paper's and this add-on's), collapsed at first."""
    bl_idname = "VIEW3D_PT_sdf_preview_advanced"
    bl_label = "Advanced"
    bl_space_type = "VIEW_3D"
    bl_parent_id = "VIEW3D_PT_sdf_preview"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        s = context.scene.sdf_preview
        col = self.layout.column()
        col.use_property_split = True
        for prop in advanced_settings(s):
            col.prop(s, prop)


class IMAGE_PT_sdf_preview(SidebarPanel, bpy.types.Panel):
    """The Image Editor's sidebar, when it shows the preview: its state, errors and the toggle."""
    bl_idname = "IMAGE_PT_sdf_preview"
    bl_space_type = "IMAGE_EDITOR"

    @classmethod
    def poll(cls, context):
        from .preview import IMAGE_NAME
        space = getattr(context, "space_data", None)
        image = getattr(space, "image", None)
        return image is not None and image.name == IMAGE_NAME

    def draw(self, context):
        draw_toggle(self.layout)
        draw_status(self.layout, context)


CLASSES = (*CATEGORY_MENUS, VIEW3D_MT_sdf_add, VIEW3D_MT_sdf_presets, SDF_UL_operands, OBJECT_PT_sdf_node,
           VIEW3D_PT_sdf_preview, VIEW3D_PT_sdf_preview_advanced, IMAGE_PT_sdf_preview)


def register_menus():
    bpy.types.VIEW3D_MT_add.append(draw_add_menu)


def unregister_menus():
    bpy.types.VIEW3D_MT_add.remove(draw_add_menu)
