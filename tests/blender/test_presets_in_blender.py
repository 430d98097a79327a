"""Presets become empties (named, the hierarchy is the operator tree) and come back losslessly."""
import math

import numpy as np
import pytest

from addon.core import catalog, preset
from addon.core.scene import (Camera, Light, Material, RenderSettings, Scene, World, make_node)
from addon.gpu.settings import ground_truth


def every_kind_scene() -> Scene:
    """One node of every kind, non-default values, nested operators, all light types, ortho camera."""
    prims = [make_node(f"P_{k.name}", k.name, location=(i * 0.7, 0.1 * i, 0.05 * i),
                       rotation_euler=(0.1 * i, -0.05 * i, 0.2), scale=(1.0, 1.0 + 0.01 * i, 0.9),
                       material=Material(color=(0.1 + 0.02 * i, 0.5, 0.9), roughness=0.3,
                                         checker_color=(0.2, 0.1, 0.0), checker_size=0.25 * (i % 3)))
             for i, k in enumerate(catalog.kinds(catalog.PRIMITIVE))]
    ops = []
    for j, k in enumerate(k for k in catalog.kinds() if k.category != catalog.PRIMITIVE):
        params = {p.name: (tuple(x for x in p.default) if p.is_vector else p.default) for p in k.params}
        if "k" in params:
            params["k"] = 0.3
        ops.append(make_node(f"O_{k.name}", k.name, params, location=(0, 2.0 + j, 0), children=[
            make_node(f"O_{k.name}_a", "box", {"size": (0.5, 0.4, 0.3)}),
            make_node(f"O_{k.name}_b", "sphere", {"radius": 0.2}, location=(0.2, 0, 0))]))
    lights = (Light(type="SUN", name="Sun", rotation_euler=(0.5, 0.1, 0.2), energy=2.5, angle=0.1),
              Light(type="POINT", name="Point", location=(1, 2, 3), energy=500.0, radius=0.3, color=(1, 0.5, 0.25)),
              Light(type="SPOT", name="Spot", location=(-1, 0, 4), rotation_euler=(0.3, 0, 0), energy=800.0,
                    spot_size=0.9, spot_blend=0.3, radius=0.1),
              Light(type="AREA", name="Area", location=(0, -3, 2), rotation_euler=(1.2, 0, 0), energy=300.0,
                    size=2.0, size_y=0.5, shape="RECTANGLE", cast_shadows=False))
    cam = Camera(type="ORTHO", ortho_scale=12.0, location=(1, -9, 3), rotation_euler=(1.3, 0, 0.05),
                 sensor_fit="VERTICAL", shift_x=0.05, shift_y=-0.1, clip_start=0.5, clip_end=80.0)
    return Scene(name="Every kind", camera=cam, lights=lights, world=World(color=(0.2, 0.3, 0.4), strength=0.8),
                 render=RenderSettings(resolution=(320, 200), resolution_percentage=50, spp=4, shadows=False,
                                       ambient_occlusion=True, fog_density=0.01),
                 objects=(make_node("Root", "union", children=prims), *ops))


def _roundtrip(bpy, model):
    from addon.blender.build import build_scene
    from addon.blender.extract import read_scene
    build_scene(model, bpy.context.scene)
    return read_scene(bpy.context.scene)


@pytest.mark.parametrize("name", [p.stem for p in sorted(preset.PRESET_DIR.glob("*.json"))])
def test_builtin_preset_round_trips(bpy_mod, fresh, name):
    model = preset.load(name)
    back = _roundtrip(bpy_mod, model)
    assert preset.to_dict(back) == preset.to_dict(model)
    assert back == model


def test_every_kind_round_trips_and_builds_a_named_hierarchy(bpy_mod, fresh):
    model = every_kind_scene()
    back = _roundtrip(bpy_mod, model)
    assert preset.to_dict(back) == preset.to_dict(model)
    objs = bpy_mod.data.objects
    root = objs["Root"]
    assert root.sdf.kind == "union" and root.type == "EMPTY"
    assert {c.name for c in root.children} == {n.name for n in model.objects[0].children}
    sub = objs["O_subtraction"]
    assert [c.name for c in sorted(sub.children, key=lambda c: c.sdf.order)] == ["O_subtraction_a", "O_subtraction_b"]
    assert objs["P_sphere"].empty_display_type == "SPHERE"
    assert objs["P_box"].empty_display_type == "CUBE"
    assert bpy_mod.context.scene.camera.data.type == "ORTHO"


def test_user_parenting_with_parent_inverse_is_resolved(bpy_mod, fresh):
    """Ctrl+P-style parenting (a parent inverse) still extracts the right local transform."""
    from addon.blender.build import new_sdf_empty
    from addon.blender.extract import read_scene
    coll = bpy_mod.context.scene.collection
    op = new_sdf_empty("Op", "union", collection=coll)
    op.location = (1.0, 2.0, 3.0)
    op.rotation_euler = (0.0, 0.0, math.pi / 2)
    child = new_sdf_empty("Kid", "sphere", {"radius": 0.4}, collection=coll)
    child.location = (5.0, 0.0, 0.0)
    bpy_mod.context.view_layer.update()
    child.parent = op
    child.matrix_parent_inverse = op.matrix_world.inverted()
    bpy_mod.context.view_layer.update()
    (node,) = read_scene(bpy_mod.context.scene).objects
    kid = node.children[0]
    world = node.transform.matrix() @ kid.transform.matrix()
    assert np.allclose(world[:3, 3], (5.0, 0.0, 0.0), atol=1e-5)


def test_blender_and_direct_paths_give_the_same_image(bpy_mod, fresh, renderer):
    from addon.blender.headless import load_preset
    via_blender = load_preset("primitives")
    direct = preset.load("primitives")
    size = (64, 36)
    a = renderer.render(via_blender, ground_truth(), size=size)
    b = renderer.render(direct, ground_truth(), size=size)
    assert np.array_equal(a.rgba, b.rgba)
    assert np.array_equal(a.depth, b.depth)
