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
from ..gpu.settings import METHODS

INT_MAX = 2 ** 31 - 1


def param_group_name(kind: str) -> str:
    return f"params_{kind}"


def _blender_property(p: Param):
    kw = {"name": p.name.replace("_", " ").title(), "description": p.description or p.name}
    lo = p.min if p.min is not None else None
    hi = p.max if p.max is not None else None
    if p.type == "float":
        subtype = "DISTANCE" if p.unit == "m" else "ANGLE" if p.unit == "rad" else "NONE"
        kw.update(default=float(p.default), subtype=subtype, precision=4 if p.unit != "rad" else 3)
        if lo is not None:
            kw["min"] = lo
        if hi is not None:
            kw["max"] = hi
        if subtype == "ANGLE":
            kw["step"] = 100
        return FloatProperty(**kw)
    if p.type == "int":
        kw.update(default=int(p.default), min=int(lo) if lo is not None else -INT_MAX,
                  max=int(min(hi, INT_MAX)) if hi is not None else INT_MAX)
        return IntProperty(**kw)
    if p.type == "bool":
        return BoolProperty(default=bool(p.default), **kw)
    if p.type == "vec3":
        kw.update(size=3, default=tuple(float(v) for v in p.default),
                  subtype="XYZ_LENGTH" if p.unit == "m" else "XYZ")
        if lo is not None:
            kw["min"] = lo
        if hi is not None:
            kw["max"] = hi
        return FloatVectorProperty(**kw)
    if p.type == "ivec3":
        kw.update(size=3, default=tuple(int(v) for v in p.default), subtype="XYZ",
                  min=int(lo) if lo is not None else -INT_MAX, max=int(min(hi, INT_MAX)) if hi is not None else INT_MAX)
        return IntVectorProperty(**kw)
    if p.type == "bvec3":
        return BoolVectorProperty(size=3, default=tuple(bool(v) for v in p.default), subtype="XYZ", **kw)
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
                         description="What this empty is in the SDF scene"),
    "order": IntProperty(name="Operand Order", default=0, min=0,
                         description="Position among the operands of the parent operator (subtraction: 0 is the base)"),
    "color": FloatVectorProperty(name="Color", subtype="COLOR", size=3, default=(0.8, 0.8, 0.8), min=0.0, max=1.0),
    "roughness": FloatProperty(name="Roughness", default=0.5, min=0.0, max=1.0),
    "checker_color": FloatVectorProperty(name="Checker Color", subtype="COLOR", size=3, default=(0.1, 0.1, 0.1),
                                         min=0.0, max=1.0),
    "checker_size": FloatProperty(name="Checker Size", default=0.0, min=0.0, max=1e4, subtype="DISTANCE",
                                  description="Size of a checker square in the node's local space; 0 turns it off"),
}
for _group, _kind in zip(PARAM_GROUPS, catalog.kinds()):
    _object_annotations[param_group_name(_kind.name)] = PointerProperty(type=_group)

SDFObjectProps = type("SDFObjectProps", (bpy.types.PropertyGroup,), {"__annotations__": _object_annotations})


_SPP_ITEMS = [("1", "1", "One sample per pixel"), ("4", "4", "4 samples (2x2)"), ("16", "16", "16 samples (4x4)")]
_MODE_ITEMS = [("conservative", "Conservative", "Cone test: a head start never passes a surface its pixels see"),
               ("paper", "Paper", "The paper's head start: inflated SDFs and a large epsilon")]


class SDFSceneSettings(bpy.types.PropertyGroup):
    method: EnumProperty(name="Method", items=[(m, m.title(), "") for m in METHODS], default="skipping")
    lowres_factor: IntProperty(name="Low-res Factor", default=4, min=2, max=8,
                               description="The pre-pass runs at 1/factor of the resolution per axis")
    scale_factor: FloatProperty(name="SDF Scale", default=1.005, min=1.0, max=2.0, precision=4,
                                description="Pre-pass inflation of every primitive about its origin")
    early_eps: FloatProperty(name="Early Epsilon", default=0.05, min=1e-5, max=10.0, precision=4,
                             subtype="DISTANCE", description="Pre-pass termination distance (scene units)")
    head_start_mode: EnumProperty(name="Head Start", items=_MODE_ITEMS, default="conservative")
    spp: EnumProperty(name="Samples", items=_SPP_ITEMS, default="1")
    shadows: BoolProperty(name="Shadows", default=True)
    ambient_occlusion: BoolProperty(name="Ambient Occlusion", default=False)
    fog_density: FloatProperty(name="Fog Density", default=0.0, min=0.0, max=100.0, precision=4)
    resolution_percentage: IntProperty(name="Preview Resolution %", default=100, min=1, max=100, subtype="PERCENTAGE",
                                       description="Preview size relative to the scene's render resolution")
    live: BoolProperty(name="Live Preview", default=False)
    # last frame, for the N-panel
    last_error: StringProperty(name="Last Error", default="")


CLASSES = (*PARAM_GROUPS, SDFObjectProps, SDFSceneSettings)


def register_properties():
    bpy.types.Object.sdf = PointerProperty(type=SDFObjectProps)
    bpy.types.Scene.sdf_preview = PointerProperty(type=SDFSceneSettings)


def unregister_properties():
    for owner, name in ((bpy.types.Object, "sdf"), (bpy.types.Scene, "sdf_preview")):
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
