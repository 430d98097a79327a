"""The paper's four scenes: empties in Blender, the same image both ways, finite, converged."""
import json

import pytest

from addon.core import catalog, preset
from addon.studies.gallery import PAPER_SCENES, STEP_LIMIT_MAX_FRACTION, gallery

SIZE = (96, 54)


@pytest.mark.parametrize("name", PAPER_SCENES)
def test_loads_as_named_empties_with_the_operator_tree(bpy_mod, fresh, name):
    from addon.blender.build import build_scene
    raw = json.loads(preset.resolve(name).read_text())
    build_scene(preset.load(name), bpy_mod.context.scene)
    objs = bpy_mod.data.objects
    for o in raw["objects"]:
        empty = objs[o["name"]]
        assert empty.type == "EMPTY" and empty.sdf.kind == o["kind"]
        assert (empty.parent.name if empty.parent else None) == o.get("parent")
    ops = [o for o in raw["objects"] if catalog.get(o["kind"]).category != catalog.PRIMITIVE]
    assert ops or name == "primitives", "built from operators, not just primitives"


def test_same_image_through_blender_finite_and_converged(bpy_mod, fresh, renderer, tmp_path):
    from addon.blender.headless import load_preset
    rows = gallery(tmp_path, SIZE, PAPER_SCENES, blender_loader=load_preset, renderer=renderer)
    for r in rows:
        assert r["same_through_blender"] is True, r["scene"]
        assert r["nonfinite_pixels"] == 0, r["scene"]
        assert r["step_limit_fraction"] < STEP_LIMIT_MAX_FRACTION, r["scene"]
        assert (tmp_path / r["image"]).stat().st_size > 1000


def test_scene_contents_match_the_paper():
    kinds = {name: {o.kind for o in preset.load(name).walk()} for name in PAPER_SCENES}
    scenes = {name: preset.load(name) for name in PAPER_SCENES}
    prims = [n for n in scenes["primitives"].walk() if n.spec.category == catalog.PRIMITIVE and n.kind != "plane"]
    assert len(prims) >= 20 and len({n.kind for n in prims}) >= 18
    assert any(n.material.has_checker for n in scenes["primitives"].walk() if n.kind == "plane")
    assert [li.type for li in scenes["primitives"].lights] == ["SUN"]
    assert {"box", "repeat"} <= kinds["columns"]
    assert sum(li.type == "POINT" and li.cast_shadows for li in scenes["columns"].lights) >= 6
    assert {"terrain", "flutes", "repeat"} <= kinds["temple"]
    reps = [n for n in scenes["temple"].walk() if n.kind == "repeat"]
    assert sum(n.param("count")[0] * max(n.param("count")[1], 1) for n in reps) >= 12
    cam = scenes["temple"].camera
    assert sum(c * c for c in cam.location[:2]) ** 0.5 >= 50
    assert {"subtraction", "mirror", "repeat", "polar_repeat"} <= kinds["sponza"]
    import numpy as np
    from addon.core.mathutil import euler_xyz_matrix
    sponza = {n.name: n for n in scenes["sponza"].walk()}
    # two storeys of arcades: the arcades repeated upward, their openings cut by subtraction
    assert sponza["Storeys"].param("count")[2] >= 2 and sponza["Storeys"].param("spacing")[2] > 3
    assert [c.kind for c in sponza["Long Arcade"].children][0] == "box"
    # the camera inside the atrium (between the arcade walls, below the cornice), the sun from above
    cam = scenes["sponza"].camera.location
    wall_x, wall_y = sponza["Long Wall"].transform.location[0], sponza["Short Wall"].transform.location[1]
    assert abs(cam[0]) < wall_x and abs(cam[1]) < wall_y and 0 < cam[2] < sponza["Cornice Block"].transform.location[2]
    sun = scenes["sponza"].lights[0]
    down = euler_xyz_matrix(*sun.rotation_euler) @ np.array([0.0, 0.0, -1.0])
    assert sun.type == "SUN" and down[2] < -0.7
    # the temple: stepped slabs and a roof above its columns
    temple = {n.name: n for n in scenes["temple"].walk()}
    steps = [n for name, n in temple.items() if name.startswith("Step")]
    assert len(steps) >= 3 and len({n.transform.location[2] for n in steps}) == len(steps)
    assert temple["Roof"].transform.location[2] > temple["Long Colonnades"].transform.location[2]
