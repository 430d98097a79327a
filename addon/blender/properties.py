"""Blender properties generated from the catalog: a new node kind needs no UI code.

Every object carries `obj.sdf`: its node kind, one parameter group per kind (only the
group of its kind is used), its material and its operand order. Every scene carries
`scene.sdf_preview`: the preview's method and tracer settings.
"""
from __future__ import annotations

import bpy
from bpy.props import (BoolProperty, BoolVectorProperty, EnumProperty, FloatProperty, FloatVectorProperty,
                       IntProperty, IntVectorProperty, PointerProperty, StringProperty)

import math
from dataclasses import replace

from ..core import catalog
from ..core.fields import Field
from ..core.scene import SPP_CHOICES, Material, RenderSettings
from ..gpu import methods
from ..gpu.settings import HEAD_START_MODES, TraceSettings

INT_MAX = 2 ** 31 - 1


def param_group_name(kind: str) -> str:
    return f"params_{kind}"


SOFT_LENGTH = 10.0          # metres: the slider's range; typing goes to the hard limit
SOFT_COUNT = 64


def _float_limits(kw: dict, p: Field, soft: bool):
    """A float property's unit and limits: the catalog's hard ones, and a slider range of
    SOFT_LENGTH either way within them."""
    if p.unit == "m":
        kw["unit"] = "LENGTH"
    if p.min is not None:
        kw["min"] = p.min
    if p.max is not None:
        kw["max"] = p.max
    if soft:
        kw["soft_min"] = max(p.min, -SOFT_LENGTH) if p.min is not None else -SOFT_LENGTH
        kw["soft_max"] = min(p.max, SOFT_LENGTH) if p.max is not None else SOFT_LENGTH


# `//` paths: Blender 4.5 added the option that says a path property takes them (5.0 warns without it)
BLEND_RELATIVE = {"PATH_SUPPORTS_BLEND_RELATIVE"} if bpy.app.version >= (4, 5, 0) else set()


def field_property(p: Field, **ui):
    """The Blender property of a value a user sets, from its description (core/fields.py): its
    default, hard range, unit, subtype, label and tooltip; `ui` adds what only the interface has
    (soft limits, precision, enum items). Node parameters, materials, the render settings and the
    tracer's settings all come through here."""
    desc = p.description[:1].upper() + p.description[1:] if p.description else p.display_name
    # (no update callbacks: with one registered, the bpy module of Blender 4.2 crashes when Python
    # exits; an empty's display follows its parameters from a depsgraph handler instead)
    kw = {"name": p.display_name, "description": desc}
    lo, hi = p.min, p.max
    if p.choices:
        items = ui.pop("items", None) or [(str(c), str(c).replace("_", " ").title(), "") for c in p.offered]
        return EnumProperty(items=items, default=str(p.default), **kw, **ui)
    if p.type == "float":
        subtype = "DISTANCE" if p.unit == "m" else "ANGLE" if p.unit == "rad" else (
            "FACTOR" if (lo, hi) == (0.0, 1.0) else "NONE")
        kw.update(default=float(p.default), subtype=subtype, precision=4 if p.unit != "rad" else 3)
        if p.unit == "rad":
            kw["unit"] = "ROTATION"
        _float_limits(kw, p, soft=p.unit in ("m", "rad/m", "") and subtype != "FACTOR")
        if subtype == "ANGLE":
            kw["step"] = 100
        return FloatProperty(**{**kw, **ui})
    if p.type == "int":
        kw.update(default=int(p.default), min=int(lo) if lo is not None else -INT_MAX,
                  max=int(min(hi, INT_MAX)) if hi is not None else INT_MAX,
                  soft_max=int(min(hi, SOFT_COUNT)) if hi is not None else SOFT_COUNT)
        kw["soft_min"] = kw["min"] if kw["min"] >= 0 else -SOFT_COUNT
        if p.unit == "%":
            kw["subtype"] = "PERCENTAGE"
        return IntProperty(**{**kw, **ui})
    if p.type == "bool":
        return BoolProperty(default=bool(p.default), **kw, **ui)
    if p.type == "vec3":
        kw.update(size=3, default=tuple(float(v) for v in p.default),
                  subtype="COLOR" if p.unit == "color" else "XYZ_LENGTH" if p.unit == "m" else "XYZ")
        _float_limits(kw, p, soft=p.unit != "color")
        return FloatVectorProperty(**{**kw, **ui})
    if p.type == "ivec3":
        kw.update(size=3, default=tuple(int(v) for v in p.default), subtype="XYZ",
                  min=int(lo) if lo is not None else -INT_MAX, max=int(min(hi, INT_MAX)) if hi is not None else INT_MAX,
                  soft_min=0 if (lo is not None and lo >= 0) else -SOFT_COUNT,
                  soft_max=int(min(hi, SOFT_COUNT)) if hi is not None else SOFT_COUNT)
        return IntVectorProperty(**{**kw, **ui})
    if p.type == "bvec3":
        return BoolVectorProperty(size=3, default=tuple(bool(v) for v in p.default), subtype="XYZ", **kw, **ui)
    if p.type == "str":
        if p.unit == "path":
            return StringProperty(default=str(p.default), subtype="FILE_PATH", options=BLEND_RELATIVE, **kw)
        return StringProperty(default=str(p.default), **kw)
    raise AssertionError(p.type)


def _make_param_group(kind: catalog.NodeKind):
    annotations = {p.name: field_property(p) for p in kind.params}
    return type(f"SDF_PG_params_{kind.name}", (bpy.types.PropertyGroup,), {"__annotations__": annotations})


def _kind_items():
    items = [("NONE", "None", "Not an SDF node", 0)]
    for i, k in enumerate(catalog.kinds(), start=1):
        items.append((k.name, k.label, k.description, i))
    return items


PARAM_GROUPS = [_make_param_group(k) for k in catalog.kinds()]

_object_annotations = {
    "kind": EnumProperty(name="SDF Kind", items=_kind_items(), default="NONE",
                         description="What this empty is in the SDF scene (None: an ordinary empty)"),
    "order": IntProperty(name="Operand Order", default=0, min=0, soft_max=SOFT_COUNT,
                         description="Position among the operands of the parent operator (subtraction: 0 is the "
                                     "shape the others are cut from)"),
    # the material: core/scene.Material's fields
    **{name: field_property(fd, **({"soft_max": SOFT_LENGTH} if fd.unit == "m" else {}))
       for name, fd in Material.FIELDS.items()},
    # (no poll callback, as no update callback: with one registered the bpy module of Blender 4.2
    # crashes when Python exits; extract.mesh_source refuses an object without geometry)
    "mesh_object": PointerProperty(
        name="Mesh Object", type=bpy.types.Object,
        description="A Mesh node's geometry: this object's, evaluated (modifiers applied), in its own "
                    "coordinates, placed by the node's empty; empty: the node's file"),
    "text_block": PointerProperty(
        name="Text", type=bpy.types.Text,
        description="A Custom GLSL node's code: this text block's ('float sdf(vec3 p, ...)'); empty: the node's file"),
}
for _group, _kind in zip(PARAM_GROUPS, catalog.kinds()):
    _object_annotations[param_group_name(_kind.name)] = PointerProperty(type=_group)

SDFObjectProps = type("SDFObjectProps", (bpy.types.PropertyGroup,), {"__annotations__": _object_annotations})


_SPP_ITEMS = [(str(n), str(n), f"{n} sample{'s' if n > 1 else ''} per pixel ({math.isqrt(n)}x{math.isqrt(n)})")
              for n in SPP_CHOICES]
_MODE_LABELS = {"conservative": ("Conservative", "Cone test: a head start never passes a surface its pixels see"),
                "paper": ("Paper", "The paper's head start: inflated SDFs and a large epsilon (can miss thin "
                                   "features)")}
_MODE_ITEMS = [(m, *_MODE_LABELS[m]) for m in HEAD_START_MODES]
METHOD_ITEMS = [(e.name, e.label, e.description[:1].upper() + e.description[1:])
                 for e in methods.CATALOG if e.offered]


def _trace_property(setting: str, label: str, **ui):
    """A panel property for one tracer setting (gpu/settings.py's description, with the panel's label)."""
    return field_property(replace(TraceSettings.FIELDS[setting], label=label), **ui)


def _panel_value(setting: str, **changes) -> Field:
    """A preview panel's value: the scene's render setting (its range and choices), with the
    panel's own name, default, label or meaning where they differ."""
    return replace(RenderSettings.FIELDS[setting], **changes)


#: the render settings a user sets per render (those the command line offers, `cli` in their
#: description), which the panel holds too: extract reads them, build writes them. The resolution
#: and the frame range are Blender's own (scene.render, the timeline).
SCENE_RENDER_VALUES = tuple(fd.name for fd in RenderSettings.FIELDS.values() if fd.cli)
#: where the panel's value differs from the scene's setting of that name
_PANEL_CHANGES = {"spp": dict(description="samples per pixel: the live preview shows 1 at once, then accumulates "
                                          "the rest while nothing changes")}
#: the preview panel's render values, in the order the artist reaches for them: the scene's (a new
#: render setting with `cli` is here with no more code), the final render's samples beside the
#: preview's, and the preview's share of the scene's output resolution
_SCENE_PANEL = {name: _panel_value(name, **_PANEL_CHANGES.get(name, {})) for name in SCENE_RENDER_VALUES}
PANEL_VALUES = {"spp": _SCENE_PANEL["spp"],                   # (the scene's samples first, the render's beside)
                "render_spp": _panel_value("spp", name="render_spp", default=16, label="Render Samples",
                                           description="samples per pixel of Export SDF Render (a final render, at "
                                                       "the scene's output resolution)"),
                **_SCENE_PANEL,
                "resolution_percentage": _panel_value("resolution_percentage", max=100, label="Preview Resolution %",
                                                      description="preview size relative to the scene's render "
                                                                  "resolution")}
_PANEL_UI = {"spp": {"items": _SPP_ITEMS}, "render_spp": {"items": _SPP_ITEMS},
             "fog_density": {"soft_max": 1.0}}


# the panel's tracer properties and the setting each one sets (preview.trace_settings); the names
# are those saved in .blend files
PANEL_SETTINGS = {"lowres_factor": "lowres_factor", "scale_factor": "scale_factor", "early_eps": "early_eps",
                  "head_start_mode": "head_start", "cull": "cull", "bounds": "bounds"}


class SDFSceneSettings(bpy.types.PropertyGroup):
    method: EnumProperty(name="Method", default=methods.DEFAULT, description="How the preview traces its rays",
                         items=METHOD_ITEMS)
    lowres_factor: _trace_property("lowres_factor", "Low-res Factor")
    scale_factor: _trace_property("scale_factor", "SDF Scale", soft_max=1.1, precision=4)
    early_eps: _trace_property("early_eps", "Early Epsilon", soft_max=0.5, precision=4)
    head_start_mode: _trace_property("head_start", "Head Start", items=_MODE_ITEMS)
    cull: _trace_property("cull", "Cull per Tile")
    bounds: _trace_property("bounds", "Skip by Bounds")
    # the last failure, for the panels (the live preview's own state is not saved: blender/preview.py)
    last_error: StringProperty(name="Last Error", default="",
                               description="Why the last preview frame failed")


SDFSceneSettings.__annotations__.update(
    {name: field_property(fd, **_PANEL_UI.get(name, {})) for name, fd in PANEL_VALUES.items()})

CLASSES = (*PARAM_GROUPS, SDFObjectProps, SDFSceneSettings)


def register_properties():
    bpy.types.Object.sdf = PointerProperty(type=SDFObjectProps)
    bpy.types.Scene.sdf_preview = PointerProperty(type=SDFSceneSettings)
    # the operand list's selected row (an index into bpy.data.objects): interface state, on the window
    # manager, so that clicking a row neither edits an object nor goes into the file
    bpy.types.WindowManager.sdf_operand_index = IntProperty(name="Operand", default=-1, options={"SKIP_SAVE"})


def unregister_properties():
    for owner, name in ((bpy.types.Object, "sdf"), (bpy.types.Scene, "sdf_preview"),
                        (bpy.types.WindowManager, "sdf_operand_index")):
        if hasattr(owner, name):
            delattr(owner, name)


def param_values(obj) -> dict:
    """The object's parameters for its kind, as plain Python values."""
    kind = catalog.get(obj.sdf.kind)
    group = getattr(obj.sdf, param_group_name(kind.name))
    out = {}
    for p in kind.params:
        v = getattr(group, p.name)
        if p.is_vector:
            v = tuple(v)
            if p.type == "ivec3":
                v = tuple(int(x) for x in v)
            elif p.type == "bvec3":
                v = tuple(bool(x) for x in v)
            else:
                v = tuple(float(x) for x in v)
        elif p.type == "int":
            v = int(v)
        elif p.type == "bool":
            v = bool(v)
        elif p.type == "str":
            v = bpy.path.abspath(str(v)) if p.unit == "path" else str(v)     # (`//`: the .blend's folder)
        else:
            v = float(v)
        out[p.name] = v
    return out


def set_param_values(obj, values: dict) -> None:
    kind = catalog.get(obj.sdf.kind)
    group = getattr(obj.sdf, param_group_name(kind.name))
    for p in kind.params:
        if p.name in values:
            setattr(group, p.name, values[p.name])
