"""The add-on's preferences: which GPU renders (EGL device index), and the warning for a CPU driver."""
from __future__ import annotations

import bpy
from bpy.props import IntProperty


def _package() -> str:
    """The add-on's module: bl_ext.<repo>.fast_sdf_preview installed as an extension, "addon" from the
    source tree (this package is <that>.addon.blender, or addon.blender)."""
    p = __package__ or "addon.blender"
    for suffix in (".addon.blender", ".blender"):
        if p.endswith(suffix):
            return p[:-len(suffix)]
    return p


def installed() -> bool:
    """Running as an installed add-on or extension (not imported from the source tree, as the tests
    and the command line do: preferences of a module Blender does not know as an add-on crash
    Blender 4.2 when it exits)."""
    return _package() != "addon"


class SDF_AddonPreferences(bpy.types.AddonPreferences):
    bl_idname = _package()

    device_index: IntProperty(
        name="GPU (EGL device)", default=0, min=0, max=15,
        description="Which EGL device renders the preview on Linux, on a machine with several GPUs (0: the "
                    "first). Takes effect when the preview starts again")

    def draw(self, context):
        from .preview import live
        layout = self.layout
        layout.prop(self, "device_index")
        device = live.device
        if device:
            layout.label(text=f"Rendering on: {device}")
            if is_software(device):
                layout.label(text="A CPU driver: the preview is far slower than on a GPU", icon="ERROR")


def is_software(device: str) -> bool:
    from ..gpu.context import is_software as soft
    return soft(device)


def device_index() -> int:
    """The preferences' device, 0 when the add-on runs without its preferences (the bpy module)."""
    try:
        prefs = bpy.context.preferences.addons[_package()].preferences
    except (KeyError, AttributeError):
        return 0
    return int(getattr(prefs, "device_index", 0))


CLASSES = (SDF_AddonPreferences,) if installed() else ()
