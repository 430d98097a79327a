"""Headless Blender (`blender -b` or the bpy module): fresh scenes, presets and .blend files in
(the scene model is then read by extract.read_scene, as everywhere), .blend files out."""
from __future__ import annotations

from pathlib import Path

import bpy

from ..core import preset
from ..core.scene import Scene
from ..gpu import methods
from . import register
from .build import build_scene
from .extract import read_scene


def fresh_scene():
    """An empty factory scene with the add-on registered."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    register()
    from . import preview
    preview.stop_live()
    preview.set_background_live(False)
    return bpy.context.scene


def load_preset(name_or_path) -> Scene:
    """preset -> empties in a fresh scene -> the scene model read from them (the path `render` takes)."""
    return read_scene(open_scene(name_or_path))


def is_blend(name_or_path) -> bool:
    return str(name_or_path).lower().endswith(".blend")


def open_scene(name_or_path, trust_python: bool = False):
    """The Blender scene to render: a preset built into a fresh scene (its keys as F-curves), or a
    .blend file opened (its active scene, with whatever animation and drivers it has). Drivers'
    Python expressions run restricted (the names Blender allows without auto-execution) unless
    `trust_python`, Blender's -y."""
    if not is_blend(name_or_path):
        model = preset.load(name_or_path)
        scene = fresh_scene()
        build_scene(model, scene)
        return scene
    from pathlib import Path

    from ..core.errors import PresetError
    path = Path(name_or_path)
    if not path.is_file():
        raise PresetError(f"{path}: no such .blend file")
    register()        # before the file loads: its drivers on sdf.* properties are evaluated as it loads
    try:
        bpy.ops.wm.open_mainfile(filepath=str(path.resolve()), load_ui=False, use_scripts=trust_python)
    except RuntimeError as e:
        reason = str(e).strip().splitlines()[-1].removeprefix("Error: ").strip()
        raise PresetError(f"{path}: Blender cannot open it: {reason}") from None
    register()
    return bpy.context.scene


def verify_blend(path) -> None:
    """Raise ValueError unless `path` is a whole .blend: its header, a DNA1 block and the closing
    ENDB block (Blender itself then says "Missing DNA block" of a file cut short by a full disk).
    A zstd-compressed file is decompressed first (zstandard comes with bpy)."""
    data = Path(path).read_bytes()
    if data[:4] == b"\x28\xb5\x2f\xfd":
        import io

        import zstandard
        try:
            with zstandard.ZstdDecompressor().stream_reader(io.BytesIO(data)) as r:
                data = r.read()
        except zstandard.ZstdError as e:
            raise ValueError(f"the compressed .blend does not decompress ({e})") from None
    if not data.startswith(b"BLENDER"):
        raise ValueError("it is not a .blend (no BLENDER header)")
    if b"DNA1" not in data or b"ENDB" not in data[-64:]:
        raise ValueError("the .blend is cut short (no DNA1 or ENDB block)")


def save_blend(path) -> None:
    from ..core.fileio import atomic_write
    # create=False: Blender backs up a file already at its path (a `.tmp.blend1` beside the .blend)
    atomic_write(path, lambda tmp: bpy.ops.wm.save_as_mainfile(filepath=str(tmp), copy=True, check_existing=False),
                 verify=verify_blend, create=False)


def operator_preview(name_or_path, out, size=None, method: str = methods.DEFAULT) -> dict:
    """Through the add-on's operators, as a user would: sdf.load_preset, then sdf.preview_toggle;
    the "SDF Preview" image is written to `out` (PNG). Returns the frame's stats."""
    import json

    import numpy as np

    from ..core.errors import PresetError
    from ..core.imagefile import write_png
    path = preset.resolve(name_or_path)
    fresh_scene()
    try:
        bpy.ops.sdf.load_preset(filepath=str(path))
    except RuntimeError as e:                      # the operator's report, as Blender raises it
        raise PresetError(str(e).replace("Error: ", "", 1).strip()) from None
    scene = bpy.context.scene
    if size:
        scene.render.resolution_x, scene.render.resolution_y = size
        scene.render.resolution_percentage = 100
    scene.sdf_preview.method = method
    bpy.ops.sdf.preview_toggle()
    img = bpy.data.images["SDF Preview"]
    w, h = img.size
    pixels = np.empty(w * h * 4, np.float32)
    img.pixels.foreach_get(pixels)
    write_png(out, pixels.reshape(h, w, 4))
    return json.loads(img["sdf_stats"])


def bake_preset(name_or_path, out, resolution: int = 256) -> dict:
    """`blender -b --python-expr` or the bpy module: preset -> empties -> extraction -> bake to .ply,
    .obj or .vdb (the `mesh` command's work, through Blender). Returns the bake's stats."""
    from ..gpu.sampling import bake_to_file
    from . import glthread
    return bake_to_file(load_preset(name_or_path), resolution, out, glthread.renderer()).stats
