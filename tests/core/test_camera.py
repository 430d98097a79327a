"""Blender's view plane: sensor fit, shift, orthographic scale."""
import numpy as np
import pytest

from addon.core.camera import pixel_rays, view_plane, world_to_pixel
from addon.core.scene import Camera


def test_auto_fit_uses_sensor_width_for_the_larger_side():
    cam = Camera(lens=50.0, sensor_width=36.0)
    land = view_plane(cam, 1920, 1080)
    assert land.width == pytest.approx(36 / 50)
    assert land.height == pytest.approx(36 / 50 * 1080 / 1920)
    port = view_plane(cam, 1080, 1920)
    assert port.height == pytest.approx(36 / 50)


def test_fixed_fits_and_shift():
    cam = Camera(lens=35.0, sensor_width=36.0, sensor_height=24.0, sensor_fit="VERTICAL", shift_x=0.1, shift_y=-0.2)
    vp = view_plane(cam, 800, 600)
    assert vp.height == pytest.approx(24 / 35)
    pix = vp.height / 600
    assert vp.xmin == pytest.approx((-400 + 0.1 * 600) * pix)
    assert vp.ymin == pytest.approx((-300 - 0.2 * 600) * pix)


def test_ortho_scale_spans_the_fitted_side():
    vp = view_plane(Camera(type="ORTHO", ortho_scale=10.0), 400, 200)
    assert (vp.width, vp.height) == pytest.approx((10.0, 5.0))


@pytest.mark.parametrize("cam", [Camera(), Camera(type="ORTHO", ortho_scale=4.0, shift_x=0.2),
                                 Camera(rotation_euler=(1.0, 0.3, -0.5), shift_y=0.3, sensor_fit="HORIZONTAL")])
def test_rays_and_projection_agree(cam):
    rng = np.random.default_rng(0)
    px = rng.uniform(0, [320, 200], (50, 2))
    ro, rd, tmin, zs = pixel_rays(cam, 320, 200, px)
    pts = ro + rd * 7.0
    back = world_to_pixel(cam, 320, 200, pts)
    assert np.allclose(back[:, :2], px, atol=1e-6)
    assert np.allclose(back[:, 2], 7.0 * zs)
