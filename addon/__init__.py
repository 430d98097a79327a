"""Fast SDF Preview: SDF empties in Blender, traced with the Skipping Spheres method.

Only `register`/`unregister` touch Blender, and they import the Blender layer lazily, so
`python -m addon ...` and the core/gpu/eval packages run without bpy.
"""
from __future__ import annotations

__version__ = "0.1.0"


def register():
    from .blender import register as _register
    _register()


def unregister():
    from .blender import unregister as _unregister
    _unregister()
