"""Blender properties generated from the catalog: a new node kind needs no UI code.

Every object carries `obj.sdf`: its node kind, one parameter group per kind (only the
group of its kind is used), its material and its operand order. Every scene carries
`scene.sdf_preview`: the preview's method and tracer settings.
"""
from __future__ import annotations

import bpy
from bpy.props import (BoolProperty, BoolVectorProperty, EnumProperty, FloatProperty, FloatVectorProperty,
                       IntProperty, IntVectorProperty, PointerProperty, StringProperty)

from ..core import catalog
from ..core.catalog import Param
from ..gpu import methods
from ..gpu.settings import HEAD_START_MODES, TraceSettings

INT_MAX = 2 ** 31 - 1


def param_group_name(kind: str) -> str:
    return f"params_{kind}"


SOFT_LENGTH = 10.0          # metres: the slider's range; typing goes to the hard limit
SOFT_COUNT = 64


def _float_limits(kw: dict, p: Param, soft: bool):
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


def _blender_property(p: Param):
    desc = p.description[:1].upper() + p.description[1:] if p.description else p.display_name
    # (no update callbacks: with one registered, the bpy module of Blender 4.2 crashes when Python
    # exits; an empty's display follows its parameters from a depsgraph handler instead)
    kw = {"name": p.display_name, "description": desc}
    lo, hi = p.min, p.max
    if p.type == "float":
        subtype = "DISTANCE" if p.unit == "m" else "ANGLE" if p.unit == "rad" else "NONE"
        kw.update(default=float(p.default), subtype=subtype, precision=4 if p.unit != "rad" else 3)
        if p.unit == "rad":
            kw["unit"] = "ROTATION"
        _float_limits(kw, p, soft=p.unit in ("m", "rad/m", ""))
        if subtype == "ANGLE":
            kw["step"] = 100
        return FloatProperty(**kw)
    if p.type == "int":
        kw.update(default=int(p.default), min=int(lo) if lo is not None else -INT_MAX,
                  max=int(min(hi, INT_MAX)) if hi is not None else INT_MAX,
                  soft_max=int(min(hi, SOFT_COUNT)) if hi is not None else SOFT_COUNT)
        kw["soft_min"] = kw["min"] if kw["min"] >= 0 else -SOFT_COUNT
        return IntProperty(**kw)
    if p.type == "bool":
        return BoolProperty(default=bool(p.default), **kw)
    if p.type == "vec3":
        kw.update(size=3, default=tuple(float(v) for v in p.default),
                  subtype="XYZ_LENGTH" if p.unit == "m" else "XYZ")
        _float_limits(kw, p, soft=True)
        return FloatVectorProperty(**kw)
    if p.type == "ivec3":
        kw.update(size=3, default=tuple(int(v) for v in p.default), subtype="XYZ",
                  min=int(lo) if lo is not None else -INT_MAX, max=int(min(hi, INT_MAX)) if hi is not None else INT_MAX,
                  soft_min=0 if (lo is not None and lo >= 0) else -SOFT_COUNT,
                  soft_max=int(min(hi, SOFT_COUNT)) if hi is not None else SOFT_COUNT)
        return IntVectorProperty(**kw)
    if p.type == "bvec3":
        return BoolVectorProperty(size=3, default=tuple(bool(v) for v in p.default), subtype="XYZ", **kw)
    if p.type == "str":
        if p.unit == "path":
            return StringProperty(default=str(p.default), subtype="FILE_PATH", options=BLEND_RELATIVE, **kw)
        return StringProperty(default=str(p.default), **kw)
    raise AssertionError(p.type)


def _make_param_group(kind: catalog.NodeKind):
    annotations = {p.name: _blender_property(p) for p in kind.params}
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
    "color": FloatVectorProperty(name="Color", subtype="COLOR", size=3, default=(0.8, 0.8, 0.8), min=0.0, max=1.0,
                                 description="Base colour of the surface (linear)"),
    "roughness": FloatProperty(name="Roughness", default=0.5, min=0.0, max=1.0, subtype="FACTOR",
                               description="0: a sharp highlight, 1: none (diffuse)"),
    "checker_color": FloatVectorProperty(name="Checker Color", subtype="COLOR", size=3, default=(0.1, 0.1, 0.1),
                                         min=0.0, max=1.0, description="Colour of every other checker square"),
    # (no poll callback, as no update callback: with one registered the bpy module of Blender 4.2
    # crashes when Python exits; extract.mesh_source refuses an object without geometry)
    "mesh_object": PointerProperty(
        name="Mesh Object", type=bpy.types.Object,
        description="A Mesh node's geometry: this object's, evaluated (modifiers applied), in its own "
                    "coordinates, placed by the node's empty; empty: the node's file"),
    "text_block": PointerProperty(
        name="Text", type=bpy.types.Text,
        description="A Custom GLSL node's code: this text block's ('float sdf(vec3 p, ...)'); empty: the node's file"),
    "checker_size": FloatProperty(name="Checker Size", default=0.0, min=0.0, max=1e4, soft_max=SOFT_LENGTH,
                                  subtype="DISTANCE", unit="LENGTH",
                                  description="Size of a checker square in the node's local space; 0 turns it off"),
}
for _group, _kind in zip(PARAM_GROUPS, catalog.kinds()):
    _object_annotations[param_group_name(_kind.name)] = PointerProperty(type=_group)

SDFObjectProps = type("SDFObjectProps", (bpy.types.PropertyGroup,), {"__annotations__": _object_annotations})


_SPP_ITEMS = [("1", "1", "One sample per pixel"), ("4", "4", "4 samples per pixel (2x2)"),
              ("16", "16", "16 samples per pixel (4x4)")]
_MODE_LABELS = {"conservative": ("Conservative", "Cone test: a head start never passes a surface its pixels see"),
                "paper": ("Paper", "The paper's head start: inflated SDFs and a large epsilon (can miss thin "
                                   "features)")}
_MODE_ITEMS = [(m, *_MODE_LABELS[m]) for m in HEAD_START_MODES]
_METHOD_ITEMS = [(e.name, e.label, e.description[:1].upper() + e.description[1:])
                 for e in methods.CATALOG if e.offered]


def _trace_property(setting: str, label: str, **ui):
    """A panel property for one tracer setting: its default, range, unit and tooltip from the
    setting's own description (gpu/settings.py); `ui` adds what only the interface has (soft
    limits, precision, enum items)."""
    spec, kind = TraceSettings.spec(setting), TraceSettings.type_of(setting)
    kw = dict(name=label, default=getattr(TraceSettings(), setting),
              description=spec.help[:1].upper() + spec.help[1:], **ui)
    if kind is bool:
        return BoolProperty(**kw)
    if kind is str:
        return EnumProperty(**kw)
    kw.update(min=spec.min, max=spec.max)
    if kind is int:
        return IntProperty(**kw)
    if spec.unit == "m":
        kw.update(subtype="DISTANCE", unit="LENGTH")
    return FloatProperty(**kw)


# the panel's tracer properties and the setting each one sets (preview.trace_settings); the names
# are those saved in .blend files
PANEL_SETTINGS = {"lowres_factor": "lowres_factor", "scale_factor": "scale_factor", "early_eps": "early_eps",
                  "head_start_mode": "head_start", "cull": "cull", "bounds": "bounds"}


class SDFSceneSettings(bpy.types.PropertyGroup):
    method: EnumProperty(name="Method", default=methods.DEFAULT, description="How the preview traces its rays",
                         items=_METHOD_ITEMS)
    lowres_factor: _trace_property("lowres_factor", "Low-res Factor")
    scale_factor: _trace_property("scale_factor", "SDF Scale", soft_max=1.1, precision=4)
    early_eps: _trace_property("early_eps", "Early Epsilon", soft_max=0.5, precision=4)
    head_start_mode: _trace_property("head_start", "Head Start", items=_MODE_ITEMS)
    cull: _trace_property("cull", "Cull per Tile")
    bounds: _trace_property("bounds", "Skip by Bounds")
    spp: EnumProperty(name="Samples", items=_SPP_ITEMS, default="1",
                      description="Samples per pixel: the live preview shows 1 at once, then accumulates the rest "
                                  "while nothing changes")
    render_spp: EnumProperty(name="Render Samples", items=_SPP_ITEMS, default="16",
                             description="Samples per pixel of Export SDF Render (a final render, at the scene's "
                                         "output resolution)")
    shadows: BoolProperty(name="Shadows", default=True, description="Soft shadows from every light that casts them")
    ambient_occlusion: BoolProperty(name="Ambient Occlusion", default=False,
                                    description="Darken creases and contact points")
    fog_density: FloatProperty(name="Fog Density", default=0.0, min=0.0, max=100.0, soft_max=1.0, precision=4,
                               description="Exponential fog per metre; 0 turns it off")
    resolution_percentage: IntProperty(name="Preview Resolution %", default=100, min=1, max=100, subtype="PERCENTAGE",
                                       description="Preview size relative to the scene's render resolution")
    # the last failure, for the panels (the live preview's own state is not saved: blender/preview.py)
    last_error: StringProperty(name="Last Error", default="",
                               description="Why the last preview frame failed")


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
