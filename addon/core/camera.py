"""Blender's camera model: the view plane for a frame size, and rays through pixels.

The view plane follows Blender's BKE_camera_params_compute_viewplane: sensor fit AUTO
fits the sensor width to the larger image dimension, HORIZONTAL/VERTICAL fit sensor
width/height to the image width/height, shift is in units of the fitted dimension, and
ORTHO uses ortho_scale across the fitted dimension. Pixel (0, 0) is the bottom-left, as
in Blender images and GL read-back.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .scene import Camera


@dataclass(frozen=True)
class ViewPlane:
    xmin: float
    ymin: float
    width: float
    height: float
    ortho: bool

    def as_uniform(self) -> tuple[float, float, float, float]:
        return (self.xmin, self.ymin, self.width, self.height)


def sensor_fit(cam: Camera, width: int, height: int) -> str:
    if cam.sensor_fit == "AUTO":
        return "HORIZONTAL" if width >= height else "VERTICAL"
    return cam.sensor_fit


def view_plane(cam: Camera, width: int, height: int) -> ViewPlane:
    """The frame's extent on the plane at unit distance (PERSP) or in metres (ORTHO)."""
    if cam.frustum is not None:
        x0, x1, y0, y1 = cam.frustum
        return ViewPlane(x0, y0, x1 - x0, y1 - y0, cam.type == "ORTHO")
    fit = sensor_fit(cam, width, height)
    if cam.type == "ORTHO":
        size = cam.ortho_scale
    else:
        sensor = cam.sensor_height if cam.sensor_fit == "VERTICAL" else cam.sensor_width
        size = sensor / cam.lens
    viewfac = width if fit == "HORIZONTAL" else height
    pix = size / viewfac
    dx = cam.shift_x * viewfac
    dy = cam.shift_y * viewfac
    xmin = (-0.5 * width + dx) * pix
    ymin = (-0.5 * height + dy) * pix
    return ViewPlane(xmin, ymin, width * pix, height * pix, cam.type == "ORTHO")


def camera_frame(cam: Camera) -> np.ndarray:
    """The camera's world matrix with its rotation orthonormalised (scale removed)."""
    m = cam.matrix().copy()
    basis = m[:3, :3]
    u, _, vt = np.linalg.svd(basis)
    m[:3, :3] = u @ vt
    return m


def pixel_rays(cam: Camera, width: int, height: int, pixels: np.ndarray):
    """World ray origins, unit directions and t of the near clip for (N, 2) pixel positions."""
    vp = view_plane(cam, width, height)
    m = camera_frame(cam)
    px = np.asarray(pixels, dtype=np.float64)
    x = vp.xmin + px[:, 0] / width * vp.width
    y = vp.ymin + px[:, 1] / height * vp.height
    if vp.ortho:
        local = np.stack([x, y, np.zeros_like(x)], axis=-1)
        ro = local @ m[:3, :3].T + m[:3, 3]
        rd = np.tile(-m[:3, 2], (len(px), 1))
        tmin = np.full(len(px), cam.clip_start)
        zscale = np.ones(len(px))
    else:
        dc = np.stack([x, y, -np.ones_like(x)], axis=-1)
        dc /= np.linalg.norm(dc, axis=-1, keepdims=True)
        zscale = -dc[:, 2]
        ro = np.tile(m[:3, 3], (len(px), 1))
        rd = dc @ m[:3, :3].T
        tmin = cam.clip_start / zscale
    return ro, rd, tmin, zscale


def world_to_pixel(cam: Camera, width: int, height: int, points: np.ndarray) -> np.ndarray:
    """Project (N, 3) world points to pixel coordinates and camera depth: (N, 3) = (px, py, z)."""
    vp = view_plane(cam, width, height)
    m = camera_frame(cam)
    local = (np.asarray(points, dtype=np.float64) - m[:3, 3]) @ m[:3, :3]
    z = -local[:, 2]
    if vp.ortho:
        x, y = local[:, 0], local[:, 1]
    else:
        x, y = local[:, 0] / z, local[:, 1] / z
    px = (x - vp.xmin) / vp.width * width
    py = (y - vp.ymin) / vp.height * height
    return np.stack([px, py, z], axis=-1)
