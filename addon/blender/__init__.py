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


def shutdown():
    """A clean end before the process exits: the bpy module of Blender 4.2 crashes as Python exits
    while the add-on's classes are still registered, or a driver's compiled Python expression is
    still loaded (exit code -11 after every file was written). The file's data goes first, while
    Python is alive, then the add-on."""
    if not _registered:
        return
    import bpy
    bpy.ops.wm.read_factory_settings(use_empty=True)
    unregister()
