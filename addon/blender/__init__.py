"""The Blender layer, the only package that imports bpy: properties, operators, preview."""
from __future__ import annotations

_registered = False


def register():
    global _registered
    if _registered:
        return
    import bpy
    from . import operators, properties
    for cls in properties.CLASSES + operators.CLASSES:
        bpy.utils.register_class(cls)
    properties.register_properties()
    operators.register_menus()
    _registered = True


def unregister():
    global _registered
    if not _registered:
        return
    import bpy
    from . import operators, properties
    operators.unregister_menus()
    properties.unregister_properties()
    for cls in reversed(properties.CLASSES + operators.CLASSES):
        bpy.utils.unregister_class(cls)
    _registered = False
