"""Export for comparison: the accelerated frame, and on request the ground truth, a FLIP error
map and the metrics, side by side. Every file is written to a temporary file and renamed."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import numpy as np

from ..core.errors import OutputError
from ..core.fileio import atomic_write_text
from ..core.imagefile import write_frame, write_image
from ..gpu import methods
from ..gpu.settings import ground_truth
from . import glthread
from .extract import read_scene
from .preview import gl_worker, trace_settings


def check_path(filepath) -> Path:
    path = Path(filepath)
    ext = path.suffix.lower()
    if ext not in (".exr", ".png"):
        raise OutputError(f"{path}: unsupported format '{path.suffix}'; use .exr or .png")
    if not path.parent.is_dir():
        raise OutputError(f"{path}: the folder {path.parent} does not exist")
    return path


def final_render(scene):
    """What a final render of the scene is (Export SDF Render): what a render shows, at the scene's
    output resolution (its render percentage, not the preview's) and the panel's Render Samples."""
    model = read_scene(scene, view=True).with_render(spp=int(scene.sdf_preview.render_spp))
    return model, trace_settings(scene), model.render.size


def resolve(filepath) -> Path:
    """A path as Blender means it: `//` is the .blend's folder."""
    import bpy
    return Path(bpy.path.abspath(str(filepath)))


def export_render(scene, filepath, compare: bool = False, progress: Callable[[int], None] = lambda i: None) -> list:
    """Background mode: read the scene and render on this thread."""
    filepath = check_path(resolve(filepath))
    model, settings, size = final_render(scene)
    return export_model(model, settings, size, filepath, compare, glthread.renderer(), progress)


def export_task(scene, filepath, compare: bool = False):
    """The interface: read the scene here (main thread), render and write on the GL thread. Returns
    the task: its progress counts the steps, setting its `cancelled` stops it between steps."""
    filepath = check_path(resolve(filepath))
    model, settings, size = final_render(scene)

    def run(renderer, task):
        return export_model(model, settings, size, filepath, compare, renderer,
                            progress=lambda i: setattr(task, "progress", i), cancelled=task.cancelled.is_set)
    return gl_worker().run(run)


def export_model(model, settings, size, filepath, compare: bool, renderer, progress: Callable[[int], None] = lambda i: None,
                 cancelled: Callable[[], bool] = lambda: False) -> list:
    """Render and write the export from a scene read earlier (no bpy here: the interface runs this on
    its GL thread); `cancelled` is asked between the steps."""
    path = check_path(filepath)
    ext = path.suffix.lower()

    def step(i):
        progress(i)
        if cancelled():
            raise OutputError(f"{path}: export cancelled (what was written stays: {', '.join(map(str, written))})"
                              if written else f"{path}: export cancelled, nothing written")
    written: list = []
    test = renderer.render(model, settings, size=size)
    written.append(write_frame(path, test))
    step(1)
    if not compare:
        return written
    ref = renderer.render(model, ground_truth(), size=size)
    step(2)
    stem = path.with_suffix("")
    written.append(write_frame(Path(f"{stem}_{methods.GROUND_TRUTH}{ext}"), ref))
    from ..eval import metrics
    a, b = metrics.display(ref.rgba), metrics.display(test.rgba)
    mean_flip = metrics.flip(a, b)
    written.append(write_image(Path(f"{stem}_flip.png"), _as_rgba(metrics.flip_error_image(a, b))))
    from ..eval.converged import ConvergedCache, against
    conv = ConvergedCache().rgba(renderer, model, size)
    step(3)
    c_test, c_ref = against(conv, test.rgba), against(conv, ref.rgba)
    result = {"method": test.stats.method, "reference": methods.GROUND_TRUTH, "width": size[0], "height": size[1],
              "converged": {"settings": "sphere, 16 spp, hit threshold 0.01 of the footprint, 4096 steps",
                            "psnr": _finite(c_test["psnr"]), "flip": c_test["flip"],
                            "reference_psnr": _finite(c_ref["psnr"]), "reference_flip": c_ref["flip"],
                            "added_psnr_db": c_ref["psnr"] - c_test["psnr"],
                            "added_flip": (c_test["flip"] - c_ref["flip"]) / max(c_ref["flip"], 1e-12)},
              "psnr": metrics.psnr(a, b), "flip": mean_flip,
              "missed_pixels": int(metrics.missed_surface(ref.depth, test.depth).sum()),
              "steps_per_pixel": test.stats.steps_per_pixel,
              "reference_steps_per_pixel": ref.stats.steps_per_pixel,
              "frame_ms": test.stats.frame_ms, "reference_frame_ms": ref.stats.frame_ms}
    try:
        result["ssim"] = metrics.ssim(a, b)
    except ImportError:
        result["ssim"] = None        # scikit-image is not bundled with the extension
    result["psnr"] = None if result["psnr"] == float("inf") else result["psnr"]
    metrics_path = Path(f"{stem}_metrics.json")
    atomic_write_text(metrics_path, json.dumps(result, indent=2) + "\n")
    written.append(metrics_path)
    progress(4)
    return written


def _finite(v: float):
    return None if v == float("inf") else v


def _as_rgba(display_rgb: np.ndarray) -> np.ndarray:
    """A display-encoded picture as the linear RGBA that write_image encodes again."""
    from ..core.imagefile import srgb_decode
    rgb = srgb_decode(display_rgb)
    return np.concatenate([rgb, np.ones(rgb.shape[:2] + (1,), np.float32)], axis=-1).astype(np.float32)
