"""The camera mapping equals Blender's own: bpy_extras.object_utils.world_to_camera_view."""
import numpy as np
import pytest

from addon.core.camera import world_to_pixel
from addon.core.scene import Camera, RenderSettings, Scene

CASES = {
    "persp_landscape": (Camera(location=(1, -8, 2), rotation_euler=(1.3, 0.1, 0.2), lens=35), (1920, 1080)),
    "persp_portrait": (Camera(location=(0, -5, 1), rotation_euler=(1.5, 0, -0.3), lens=50), (600, 1000)),
    "ortho": (Camera(type="ORTHO", ortho_scale=7.5, location=(0, -10, 3), rotation_euler=(1.2, 0, 0.4)), (800, 450)),
    "ortho_portrait_shift": (Camera(type="ORTHO", ortho_scale=3.0, shift_x=0.2, shift_y=0.1,
                                    rotation_euler=(1.5, 0, 0)), (300, 500)),
    "shift_horizontal_fit": (Camera(shift_x=-0.25, shift_y=0.15, sensor_fit="HORIZONTAL", sensor_width=24,
                                    rotation_euler=(1.4, 0, 0.1)), (400, 700)),
    "vertical_fit": (Camera(sensor_fit="VERTICAL", sensor_height=20, lens=28, rotation_euler=(1.45, 0, 0)), (1000, 400)),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_projection_matches_blender(bpy_mod, fresh, name):
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    from addon.blender.build import build_scene
    cam, (w, h) = CASES[name]
    build_scene(Scene(camera=cam, render=RenderSettings(resolution=(w, h))), bpy_mod.context.scene)
    scene = bpy_mod.context.scene
    bpy_mod.context.view_layer.update()
    rng = np.random.default_rng(4)
    pts = rng.uniform(-3, 3, (200, 3)) + np.array([0, 3, 0])
    ours = world_to_pixel(cam, w, h, pts)
    theirs = np.array([tuple(world_to_camera_view(scene, scene.camera, Vector(p))) for p in pts])
    front = ours[:, 2] > 0.2
    assert front.sum() > 50
    assert np.allclose(ours[front, 0] / w, theirs[front, 0], atol=1e-5)
    assert np.allclose(ours[front, 1] / h, theirs[front, 1], atol=1e-5)
    assert np.allclose(ours[front, 2], theirs[front, 2], atol=1e-4)
