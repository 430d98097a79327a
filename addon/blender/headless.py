"""Headless Blender (`blender -b` or the bpy module): fresh scenes, presets in, scene models out."""
from __future__ import annotations

import bpy

from ..core import preset
from ..core.scene import Scene
from . import register
from .build import build_scene
from .extract import extract_scene


def fresh_scene():
    """An empty factory scene with the add-on registered."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    register()
    return bpy.context.scene


def load_preset(name_or_path) -> Scene:
    """preset -> empties in a fresh scene -> extracted scene model (the path `render` takes)."""
    model = preset.load(name_or_path)
    scene = fresh_scene()
    build_scene(model, scene)
    return extract_scene(scene)


def save_blend(path) -> None:
    from ..core.fileio import atomic_write
    atomic_write(path, lambda tmp: bpy.ops.wm.save_as_mainfile(filepath=str(tmp), copy=True, check_existing=False))
