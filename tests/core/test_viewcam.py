"""A 3D viewport's view as the tracer's camera (issue 25, item 1), checked without a window: for a
perspective view, an orthographic one (whose near clip lies behind the view) and a camera view
zoomed and offset (an off-centre frustum), every pixel's ray is the ray the window matrix sends
through it, and the depth of a point comes back as the depth buffer's value for it."""
from __future__ import annotations

import numpy as np
import pytest

from addon.core.camera import pixel_rays, world_to_pixel
from addon.core.constants import NO_HIT_DEPTH
from addon.core.mathutil import affine_inverse, trs_matrix
from addon.core.viewcam import scaled_size, view_camera, window_depth


def frustum_matrix(l, r, b, t, n, f):
    """OpenGL's glFrustum, as Blender's perspective_m4 builds a viewport's window matrix."""
    return np.array([[2 * n / (r - l), 0, (r + l) / (r - l), 0], [0, 2 * n / (t - b), (t + b) / (t - b), 0],
                     [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)], [0, 0, -1, 0]], dtype=np.float64)


def ortho_matrix(l, r, b, t, n, f):
    return np.array([[2 / (r - l), 0, 0, -(r + l) / (r - l)], [0, 2 / (t - b), 0, -(t + b) / (t - b)],
                     [0, 0, -2 / (f - n), -(f + n) / (f - n)], [0, 0, 0, 1]], dtype=np.float64)


W, H = 64, 36
VIEW = affine_inverse(trs_matrix((1.0, -7.0, 3.0), (1.2, 0.1, 0.3), (1, 1, 1)))   # world -> view
CASES = {
    # (glFrustum's extent is on the near plane: 0.72 x 0.405 on the unit plane, a 50 mm lens's view)
    "perspective": frustum_matrix(-0.0036, 0.0036, -0.002025, 0.002025, 0.01, 1000.0),
    "camera view, zoomed and offset": frustum_matrix(-0.01, 0.05, -0.005, 0.029, 0.1, 100.0),
    "orthographic": ortho_matrix(-8.0, 8.0, -4.5, 4.5, -500.0, 500.0),
}


def _unproject(pmat, ndc_x, ndc_y, ndc_z):
    inv = np.linalg.inv(pmat @ VIEW)
    p = np.stack([ndc_x, ndc_y, ndc_z, np.ones_like(ndc_x)], axis=-1) @ inv.T
    return p[:, :3] / p[:, 3:]


@pytest.mark.parametrize("name", list(CASES))
def test_each_pixels_ray_is_the_window_matrix_ray(name):
    pmat = CASES[name]
    cam, _dm = view_camera(VIEW, pmat)
    ys, xs = np.mgrid[0:H, 0:W]
    px = np.stack([xs.ravel() + 0.5, ys.ravel() + 0.5], axis=1)
    ro, rd, tmin, _zscale = pixel_rays(cam, W, H, px)
    nx, ny = px[:, 0] / W * 2 - 1, px[:, 1] / H * 2 - 1
    a, b = _unproject(pmat, nx, ny, -np.ones_like(nx)), _unproject(pmat, nx, ny, np.ones_like(nx))
    d = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
    np.testing.assert_allclose(rd, d, atol=1e-5)
    # the ray's start (its near clip) is the near plane's point
    np.testing.assert_allclose(ro + tmin[:, None] * rd if np.ndim(tmin) else ro + tmin * rd, a, atol=1e-3)


@pytest.mark.parametrize("name", list(CASES))
def test_a_points_depth_comes_back_as_the_depth_buffers(name):
    pmat = CASES[name]
    cam, dm = view_camera(VIEW, pmat)
    rng = np.random.default_rng(1)
    # points inside the view volume
    nx, ny, nz = rng.uniform(-0.9, 0.9, (3, 200))
    pts = _unproject(pmat, nx, ny, nz)
    depth = world_to_pixel(cam, W, H, pts)[:, 2]          # the tracer's depth: along its view axis
    np.testing.assert_allclose(window_depth(depth, dm), 0.5 * nz + 0.5, atol=1e-6)
    assert window_depth(np.array([NO_HIT_DEPTH]), dm)[0] == 1.0


def test_an_orthographic_views_plane_moves_back_to_its_near_clip():
    cam, dm = view_camera(VIEW, CASES["orthographic"])
    assert cam.type == "ORTHO" and dm.shift == pytest.approx(-500.0)
    assert 0 < cam.clip_start < 1e-3 and cam.clip_end == pytest.approx(1000.0)
    origin = affine_inverse(VIEW)[:3, 3]
    back = np.asarray(cam.matrix())[:3, 3] - origin
    np.testing.assert_allclose(np.linalg.norm(back), 500.0, rtol=1e-9)


def test_the_preview_renders_small_while_the_view_moves():
    assert scaled_size(1920, 1080, 0.25) == (480, 270)
    assert scaled_size(3, 2, 0.1) == (1, 1)


@pytest.mark.parametrize("name", list(CASES))
def test_the_renderer_traces_the_viewports_rays(renderer, name):
    """The GL path through the same view plane: a ground plane's depth per pixel, as traced, is the
    analytic depth along each pixel's window-matrix ray."""
    from addon.core.scene import Scene, make_node
    cam, _dm = view_camera(VIEW, CASES[name])
    scene = Scene(camera=cam, objects=(make_node("ground", "plane"),))
    frame = renderer.render(scene, size=(W, H))
    ys, xs = np.mgrid[0:H, 0:W]
    px = np.stack([xs.ravel() + 0.5, ys.ravel() + 0.5], axis=1)
    ro, rd, _tmin, zscale = pixel_rays(cam, W, H, px)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(rd[:, 2] < 0, -ro[:, 2] / rd[:, 2], np.inf)
    want = (t * zscale).reshape(H, W)
    hit = np.isfinite(want) & (want < cam.clip_end * 0.5) & (frame.depth < 0.5 * NO_HIT_DEPTH)
    assert hit.mean() > 0.1
    np.testing.assert_allclose(frame.depth[hit], want[hit], rtol=1e-2)    # (the hit threshold, grazing)
