"""Depth maps of a sphere and a box equal analytic ray intersection through Blender cameras."""
import numpy as np
import pytest

from addon.core import reference
from addon.core.camera import pixel_rays, view_plane
from addon.core.mathutil import affine_inverse, trs_matrix
from addon.core.scene import Camera, RenderSettings, Scene, make_node
from addon.gpu.settings import ground_truth

CAMERAS = {
    "persp_landscape": (Camera(location=(0.5, -7.0, 2.0), rotation_euler=(1.3, 0.0, 0.1), lens=40.0), (96, 54)),
    "persp_portrait": (Camera(location=(-1.0, -6.0, 1.0), rotation_euler=(1.5, 0.0, -0.15), lens=50.0), (48, 80)),
    "ortho": (Camera(type="ORTHO", ortho_scale=5.0, location=(0.0, -8.0, 0.5), rotation_euler=(1.5708, 0.0, 0.0)),
              (80, 60)),
    "shifted_vertical_fit": (Camera(location=(0.0, -6.5, 0.5), rotation_euler=(1.5708, 0.0, 0.0), shift_x=0.15,
                                    shift_y=-0.1, sensor_fit="VERTICAL", sensor_height=24.0), (90, 60)),
}

SPHERE_C, SPHERE_R = np.array([0.3, 0.5, 0.6]), 1.2
BOX = dict(location=(-0.4, 0.2, 0.1), rotation_euler=(0.2, -0.3, 0.5), size=(1.4, 2.0, 1.6))


def _pixel_centres(w, h):
    ys, xs = np.mgrid[0:h, 0:w]
    return np.stack([xs.ravel() + 0.5, ys.ravel() + 0.5], axis=-1)


def analytic_sphere(cam, w, h):
    ro, rd, tmin, zs = pixel_rays(cam, w, h, _pixel_centres(w, h))
    oc = ro - SPHERE_C
    b = np.sum(oc * rd, axis=1)
    c = np.sum(oc * oc, axis=1) - SPHERE_R ** 2
    disc = b * b - c
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    hit = (disc > 0) & (t > tmin)
    return np.where(hit, t * zs, np.inf).reshape(h, w), disc.reshape(h, w)


def analytic_box(cam, w, h):
    ro, rd, tmin, zs = pixel_rays(cam, w, h, _pixel_centres(w, h))
    m = trs_matrix(BOX["location"], BOX["rotation_euler"], (1, 1, 1))
    inv = affine_inverse(m)
    o = ro @ inv[:3, :3].T + inv[:3, 3]
    d = rd @ inv[:3, :3].T
    half = 0.5 * np.asarray(BOX["size"])
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - o) / d
        t2 = (half - o) / d
    tnear = np.nanmax(np.minimum(t1, t2), axis=1)
    tfar = np.nanmin(np.maximum(t1, t2), axis=1)
    hit = (tnear < tfar) & (tnear > tmin)
    slack = (tfar - tnear).reshape(h, w)
    return np.where(hit, tnear * zs, np.inf).reshape(h, w), slack


def _render(renderer, scene, size):
    return renderer.render(scene, ground_truth(), size=size)


def _check_depth(scene, cam, size, frame, z_ref, solid):
    """Sphere tracing stops within eps * footprint of the surface (measured along the normal), before it."""
    w, h = size
    ro, rd, tmin, zs = pixel_rays(cam, w, h, _pixel_centres(w, h))
    sel = solid.ravel()
    t_ref = z_ref.ravel()[sel] / zs[sel]
    t_gpu = frame.depth.ravel()[sel] / zs[sel]
    p_ref = ro[sel] + t_ref[:, None] * rd[sel]
    e = 1e-5
    grad = np.stack([(reference.evaluate(scene, p_ref + e * ax) - reference.evaluate(scene, p_ref - e * ax)) / (2 * e)
                     for ax in np.eye(3)], axis=-1)
    cos_inc = np.abs(np.sum(grad * rd[sel], axis=1)) / np.linalg.norm(grad, axis=1)
    vp_pixel = view_plane(cam, w, h).width / w
    footprint = vp_pixel if cam.type == "ORTHO" else vp_pixel * t_gpu
    eps = ground_truth().hit_eps
    slack = 1e-5 * t_ref
    assert np.all(t_gpu <= t_ref + slack), "a hit beyond the surface"
    assert np.all(t_ref - t_gpu <= eps * footprint / np.maximum(cos_inc, 1e-3) + slack)
    assert np.all(np.abs(reference.evaluate(scene, ro[sel] + t_gpu[:, None] * rd[sel])) <= eps * footprint + slack)


@pytest.mark.parametrize("name", sorted(CAMERAS))
def test_sphere_depth_is_analytic(renderer, name):
    cam, size = CAMERAS[name]
    scene = Scene(camera=cam, objects=(make_node("S", "sphere", {"radius": SPHERE_R}, location=tuple(SPHERE_C)),),
                  render=RenderSettings(shadows=False))
    frame = _render(renderer, scene, size)
    z_ref, disc = analytic_sphere(cam, *size)
    solid = disc > 0.02          # away from the silhouette, where the hit threshold decides
    empty = disc < -0.02
    assert solid.sum() > 100 and empty.sum() > 100
    assert np.all(frame.hit[solid]) and not np.any(frame.hit[empty])
    _check_depth(scene, cam, size, frame, z_ref, solid)


@pytest.mark.parametrize("name", sorted(CAMERAS))
def test_box_depth_is_analytic(renderer, name):
    cam, size = CAMERAS[name]
    scene = Scene(camera=cam, objects=(make_node("B", "box", {"size": BOX["size"]}, location=BOX["location"],
                                                 rotation_euler=BOX["rotation_euler"]),),
                  render=RenderSettings(shadows=False))
    frame = _render(renderer, scene, size)
    z_ref, slack = analytic_box(cam, *size)
    solid = np.isfinite(z_ref) & (slack > 0.05)
    assert solid.sum() > 100
    assert np.all(frame.hit[solid])
    assert not np.any(frame.hit[~np.isfinite(z_ref) & (slack < -0.05)])
    _check_depth(scene, cam, size, frame, z_ref, solid)
    assert frame.stats.step_limit_samples == 0
