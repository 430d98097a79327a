"""Shading features do what they say: shadows from every light type, softness, AO, fog, supersampling."""
from dataclasses import replace

import numpy as np
import pytest

from addon.core.camera import world_to_pixel
from addon.core.scene import Camera, Light, Material, RenderSettings, Scene, World, make_node
from addon.gpu.settings import ground_truth

SIZE = (64, 48)
CAM = Camera(location=(0.0, -7.0, 5.0), rotation_euler=(0.95, 0.0, 0.0), lens=35.0)
LIGHTS = {
    "SUN": Light(type="SUN", rotation_euler=(0.0, 0.0, 0.0), energy=3.0, angle=0.02),
    "POINT": Light(type="POINT", location=(0.0, 0.0, 4.0), energy=2000.0, radius=0.05),
    "SPOT": Light(type="SPOT", location=(0.0, 0.0, 4.0), rotation_euler=(0.0, 0.0, 0.0), energy=2000.0,
                  spot_size=1.5, radius=0.05),
    "AREA": Light(type="AREA", location=(0.0, 0.0, 4.0), energy=2000.0, size=0.1),
}


def scene_with(light, **render):
    objs = (make_node("Ball", "sphere", {"radius": 0.8}, location=(0.0, 0.0, 1.2)),
            make_node("Floor", "plane", material=Material(color=(0.8, 0.8, 0.8))))
    return Scene(camera=CAM, lights=(light,), world=World(color=(0.05, 0.05, 0.05)), objects=objs,
                 render=RenderSettings(resolution=SIZE, **render))


def pixel_of(point):
    px = world_to_pixel(CAM, *SIZE, np.array([point]))[0]
    return int(px[1]), int(px[0])


UNDER = pixel_of((0.0, 0.0, 0.0))        # the floor straight below the ball: in its shadow
ASIDE = pixel_of((2.5, 0.0, 0.0))        # the floor to the side: lit


@pytest.mark.parametrize("ltype", sorted(LIGHTS))
def test_every_light_type_casts_a_shadow(renderer, ltype):
    on = renderer.render(scene_with(LIGHTS[ltype]), ground_truth())
    off = renderer.render(scene_with(LIGHTS[ltype], shadows=False), ground_truth())
    no_cast = renderer.render(scene_with(replace(LIGHTS[ltype], cast_shadows=False)), ground_truth())
    lum = lambda f, px: float(f.rgba[px][:3].mean())
    assert lum(on, ASIDE) > 0.1
    assert lum(on, UNDER) < 0.3 * lum(off, UNDER)
    assert lum(no_cast, UNDER) == pytest.approx(lum(off, UNDER), rel=1e-5)
    assert on.stats.steps.shadow > 0 and off.stats.steps.shadow == 0


def test_softness_follows_the_light_size(renderer):
    hard = renderer.render(scene_with(replace(LIGHTS["SUN"], angle=0.01)), ground_truth())
    soft = renderer.render(scene_with(replace(LIGHTS["SUN"], angle=0.6)), ground_truth())
    row = UNDER[0]
    # count floor pixels on the shadow row that are neither fully lit nor fully dark
    def penumbra(f):
        v = f.rgba[row, :, :3].mean(axis=1)
        lit, dark = np.percentile(v, 95), np.percentile(v, 5)
        return int(np.sum((v > dark + 0.1 * (lit - dark)) & (v < lit - 0.1 * (lit - dark))))
    assert penumbra(soft) > penumbra(hard) + 2


def test_ambient_occlusion_darkens_the_contact(renderer):
    sky = Light(type="SUN", energy=0.0)
    base = scene_with(sky, shadows=False)
    base = replace(base, world=World(color=(1.0, 1.0, 1.0)),
                   objects=(make_node("Ball", "sphere", {"radius": 0.8}, location=(0.0, 0.0, 0.8)),
                            base.objects[1]))
    plain = renderer.render(base, ground_truth())
    ao = renderer.render(base.with_render(ambient_occlusion=True), ground_truth())
    contact = pixel_of((0.0, -0.9, 0.0))
    assert ao.rgba[contact][:3].mean() < 0.9 * plain.rgba[contact][:3].mean()
    assert ao.rgba[ASIDE][:3].mean() == pytest.approx(plain.rgba[ASIDE][:3].mean(), rel=0.02)


def test_fog_fades_distance_to_the_world_colour(renderer):
    world = (0.2, 0.4, 0.6)
    s = replace(scene_with(LIGHTS["SUN"]), world=World(color=world))
    clear = renderer.render(s, ground_truth())
    foggy = renderer.render(s.with_render(fog_density=0.5), ground_truth())
    far = (2, SIZE[0] // 2)               # floor near the top of the frame: far away
    d_clear = np.abs(clear.rgba[far][:3] - world).sum()
    d_fog = np.abs(foggy.rgba[far][:3] - world).sum()
    assert d_fog < 0.2 * d_clear


def test_supersampling_sums_steps_and_smooths_edges(renderer):
    s = scene_with(LIGHTS["SUN"], shadows=False)
    one = renderer.render(s, ground_truth())
    four = renderer.render(s.with_render(spp=4), ground_truth())
    sixteen = renderer.render(s.with_render(spp=16), ground_truth())
    assert four.stats.spp == 4 and sixteen.stats.spp == 16
    ratio4 = four.stats.steps.primary / one.stats.steps.primary
    ratio16 = sixteen.stats.steps.primary / one.stats.steps.primary
    assert 3.5 < ratio4 < 4.5 and 14 < ratio16 < 18
    # 16 samples are closer to 4 samples than 1 sample is: the edges converge
    assert np.abs(sixteen.rgba - four.rgba).mean() < np.abs(sixteen.rgba - one.rgba).mean()


def test_camera_inside_a_solid_sees_the_inner_surface(renderer):
    s = Scene(camera=Camera(location=(0, 0, 0), rotation_euler=(1.5708, 0, 0)),
              objects=(make_node("Shell", "sphere", {"radius": 3.0}),), lights=(LIGHTS["POINT"],),
              render=RenderSettings(resolution=(16, 12)))
    f = renderer.render(s, ground_truth())
    assert f.hit.all()
    assert np.allclose(f.depth.max(), 3.0, rtol=0.3) and f.stats.nan_pixels == 0
