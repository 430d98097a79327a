"""The Blender layer, the only package that imports bpy: properties, operators, preview."""
from __future__ import annotations

_registered = False


def _classes():
    from . import bake, operators, prefs, properties, ui
    return prefs.CLASSES + properties.CLASSES + operators.CLASSES + ui.CLASSES + bake.CLASSES


def register():
    global _registered
    if _registered:
        return
    import bpy
    from . import bake, preview, properties, ui
    for cls in _classes():
        bpy.utils.register_class(cls)
    properties.register_properties()
    ui.register_menus()
    bake.register_menus()
    preview.register_handlers()
    _registered = True


def unregister():
    global _registered
    if not _registered:
        return
    import bpy
    from . import bake, preview, properties, ui
    preview.unregister_handlers()
    bake.unregister_menus()
    ui.unregister_menus()
    properties.unregister_properties()
    for cls in reversed(_classes()):
        bpy.utils.unregister_class(cls)
    _registered = False
