"""A 3D viewport's view as the tracer's camera, and the tracer's depth as the viewport's.

Blender gives a viewport's view as `region_3d.view_matrix` (world to view) and `window_matrix`
(view to clip: perspective, orthographic, or the camera view with its zoom and offset, all one
general frustum). The tracer's Camera takes the inverse view matrix as its frame and the frustum's
extent on the unit plane (PERSP) or in metres (ORTHO) as `frustum`, so each pixel's ray is the
ray the viewport's projection sends through that pixel. Its depth (distance along the view axis,
the EXR's Z) goes back through the same window matrix to the [0, 1] depth the viewport's depth
buffer holds, so that meshes, the grid and the overlays interleave with the SDF by depth
(blender/viewport.py draws it; no bpy here, so the tests check it without a window).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .constants import NO_HIT_DEPTH
from .mathutil import affine_inverse
from .scene import Camera


@dataclass(frozen=True)
class DepthMap:
    """How a view depth d (metres along the view axis, from the view's origin) becomes window depth:
    z = -(d + shift) in view space, clip = P22 z + P23, w = -z (perspective) or 1 (orthographic)."""
    p22: float
    p23: float
    ortho: bool
    shift: float = 0.0

    def as_uniform(self) -> tuple[float, float, float, float]:
        return (self.p22, self.p23, 1.0 if self.ortho else 0.0, self.shift)


def is_perspective(window_matrix) -> bool:
    p = np.asarray(window_matrix, dtype=np.float64)
    return abs(p[3, 2] + 1.0) < 1e-6 and abs(p[3, 3]) < 1e-6


def view_camera(view_matrix, window_matrix) -> tuple[Camera, DepthMap]:
    """The tracer's camera for a viewport's view and how its depth maps to the viewport's."""
    v = np.asarray(view_matrix, dtype=np.float64)
    p = np.asarray(window_matrix, dtype=np.float64)
    frame = affine_inverse(v)
    if is_perspective(p):
        # x_ndc = (P00 x + P02 z) / -z: on the plane z = -1, x = (x_ndc + P02) / P00
        x0, x1 = (-1.0 + p[0, 2]) / p[0, 0], (1.0 + p[0, 2]) / p[0, 0]
        y0, y1 = (-1.0 + p[1, 2]) / p[1, 1], (1.0 + p[1, 2]) / p[1, 1]
        near, far = p[2, 3] / (p[2, 2] - 1.0), p[2, 3] / (p[2, 2] + 1.0)
        cam = Camera(type="PERSP", matrix_override=tuple(float(x) for x in frame.ravel()),
                     frustum=(float(x0), float(x1), float(y0), float(y1)),
                     clip_start=float(near), clip_end=float(far))
        return cam, DepthMap(float(p[2, 2]), float(p[2, 3]), False)
    # orthographic: x_ndc = P00 x + P03
    x0, x1 = (-1.0 - p[0, 3]) / p[0, 0], (1.0 - p[0, 3]) / p[0, 0]
    y0, y1 = (-1.0 - p[1, 3]) / p[1, 1], (1.0 - p[1, 3]) / p[1, 1]
    near, far = (p[2, 3] + 1.0) / p[2, 2], (p[2, 3] - 1.0) / p[2, 2]
    # Blender's orthographic views clip from behind the view's origin (near < 0): the tracer's rays
    # start on their camera plane, so the plane moves back to the near clip
    shift = float(min(near, 0.0))
    moved = frame.copy()
    moved[:3, 3] = frame[:3, 3] + frame[:3, 2] * (-shift)      # back along +Z (the view looks down -Z)
    cam = Camera(type="ORTHO", matrix_override=tuple(float(x) for x in moved.ravel()),
                 frustum=(float(x0), float(x1), float(y0), float(y1)),
                 clip_start=float(max(near - shift, 1e-6)), clip_end=float(far - shift))
    return cam, DepthMap(float(p[2, 2]), float(p[2, 3]), True, shift)


def window_depth(depth: np.ndarray, dm: DepthMap) -> np.ndarray:
    """The tracer's depth (NO_HIT_DEPTH: nothing) as the viewport's [0, 1] depth (1: nothing)."""
    d = np.asarray(depth, dtype=np.float64)
    z = -(d + dm.shift)
    clip = dm.p22 * z + dm.p23
    ndc = clip if dm.ortho else clip / np.maximum(-z, 1e-30)
    out = np.clip(0.5 * ndc + 0.5, 0.0, 1.0)
    return np.where(d >= 0.5 * NO_HIT_DEPTH, 1.0, out)


def scaled_size(width: int, height: int, fraction: float) -> tuple[int, int]:
    """A region's size times `fraction` (the preview renders small while the view moves), at least 1."""
    return max(1, int(round(width * fraction))), max(1, int(round(height * fraction)))
