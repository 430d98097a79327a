"""The converged image of a frame: what every method's error is measured against.

Sphere tracing with CONVERGED_SPP samples per pixel (each sample's checker filtered over its own
share of the pixel), a hit threshold of 0.01 of the footprint and 4096 steps (1024 for shadow
rays): close to the pixel's true average, where two 1-sample images that differ by a hair in
where their rays land would disagree about a far checker's squares. A frame's converged image
is the same at every sample count, so it is made once per scene, shadow setting and size, and
kept in a cache folder (an EXR named after a hash of the scene, the size and the settings), so a
benchmark run, or the next one, does not pay for it twice.
"""
from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np

from ..core.errors import RenderError, SDFError
from ..core.imagefile import read_image, write_exr
from ..gpu.frame import Frame
from ..gpu.settings import CONVERGED_SPP, converged


def key(scene, size) -> str:
    text = repr((scene.with_render(spp=CONVERGED_SPP), tuple(size), sorted(converged().to_dict().items()),
                 "one sample a pass"))
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def render_converged(renderer, scene, size, settings=None) -> tuple[np.ndarray, Frame]:
    """The converged image, one sample a pass at the positions of the CONVERGED_SPP grid (as the live
    preview refines), averaged: every pass's invocations then run a sixteenth of the loops one pass of
    16 samples would, far from llvmpipe's loop cap in large scenes. Also the last pass's frame."""
    side = int(round(CONVERGED_SPP ** 0.5))
    settings = settings or converged()
    one = scene.with_render(spp=1)
    acc = None
    frame = None
    capped = 0
    for sy in range(side):
        for sx in range(side):
            frame = renderer.render(one, settings, size=size, sample_center=((sx + 0.5) / side, (sy + 0.5) / side),
                                    filter_side=side)
            acc = frame.rgba.astype(np.float64) if acc is None else acc + frame.rgba
            capped += frame.stats.capped_pixels + frame.stats.capped_texels
    if capped:
        raise RenderError(f"the converged image stopped {capped} pixels' loops at the iteration budget (llvmpipe's "
                          f"loop cap): it cannot be a reference")
    return (acc / (side * side)).astype(np.float32), frame


class ConvergedCache:
    """Converged frames by (scene, size): in memory, and as EXR files in `folder` when given."""

    def __init__(self, folder: Path | None = None):
        self.folder = Path(folder) if folder is not None else None
        self._frames: dict[str, np.ndarray] = {}
        self.rendered = 0

    def rgba(self, renderer, scene, size, label: str = "scene") -> np.ndarray:
        k = key(scene, size)
        if k in self._frames:
            return self._frames[k]
        path = self.folder / f"{label}_{size[0]}x{size[1]}_{k}.exr" if self.folder else None
        rgba = None
        if path is not None and path.is_file():
            try:
                img = read_image(path)
                rgba = np.concatenate([img["rgb"], img["alpha"][..., None]], axis=-1).astype(np.float32)
            except (SDFError, ValueError, OSError) as e:
                print(f"{path}: unreadable converged image ({str(e).splitlines()[0] if str(e) else e}); "
                      "rendering it again", file=sys.stderr)
                rgba = None
            if rgba is not None and (rgba.shape[:2] != (size[1], size[0]) or not np.isfinite(rgba).all()):
                print(f"{path}: damaged converged image (wrong size or not finite); rendering it again",
                      file=sys.stderr)
                rgba = None                  # a damaged cache file: render it again
        if rgba is None:
            rgba, frame = render_converged(renderer, scene, size)
            bad = int(np.count_nonzero(~np.isfinite(rgba).all(axis=-1)))
            if bad:
                raise RenderError(f"the converged image of {label} at {size[0]}x{size[1]} has {bad} pixels that "
                                  f"are not finite: it cannot be a reference")
            self.rendered += 1
            if path is not None:
                path.parent.mkdir(parents=True, exist_ok=True)
                write_exr(path, rgba, frame.depth, frame.steps)
        self._frames[k] = rgba
        return rgba


def against(converged_rgba: np.ndarray, rgba: np.ndarray) -> dict:
    """PSNR, SSIM and FLIP of an image against the converged one."""
    from . import metrics
    a, b = metrics.display(converged_rgba), metrics.display(rgba)
    try:
        ssim = metrics.ssim(a, b)
    except ImportError:      # scikit-image is not bundled with the extension: SSIM is left out in Blender
        ssim = None
    return {"psnr": metrics.psnr(a, b), "ssim": ssim, "flip": metrics.flip(a, b)}
