"""Exported meshes come back where and as they were (issue 24, item 9): `mesh --out x.obj` and
`x.ply` imported through Blender's own importers with their default settings land at the scene's
place, upright, with the scene's colours (OBJ is read Y up, -Z forward; both importers read vertex
colours as sRGB)."""
from __future__ import annotations

import numpy as np
import pytest

from addon.core.scene import Material, Scene, make_node

CENTRE = np.array([1.0, 2.0, 3.0])
HALF = np.array([0.3, 0.5, 0.8])            # a box longer in z than in y than in x: a turn would show
RED = (0.8, 0.1, 0.02)                      # linear


def _scene():
    return Scene(name="box", objects=(make_node("B", "box", {"size": tuple(2 * HALF)}, location=tuple(CENTRE),
                                                material=Material(color=RED)),))


def _skimage():
    import importlib.util
    return importlib.util.find_spec("skimage") is not None


@pytest.mark.skipif(not _skimage(), reason="missing: scikit-image (make venv installs it)")
@pytest.mark.parametrize("ext, importer", [(".obj", "obj_import"), (".ply", "ply_import")])
def test_an_exported_mesh_imports_in_place_upright_and_in_its_colours(fresh, bpy_mod, tmp_path, renderer, ext,
                                                                      importer):
    bpy = bpy_mod
    from addon.gpu.sampling import bake_to_file
    out = tmp_path / f"box{ext}"
    bake_to_file(_scene(), 48, out, renderer=renderer)
    before = set(bpy.data.objects)
    getattr(bpy.ops.wm, importer)(filepath=str(out))              # every option at its default
    (obj,) = [o for o in bpy.data.objects if o not in before]
    mw = np.array(obj.matrix_world)
    co = np.array([v.co[:] for v in obj.data.vertices])
    world = co @ mw[:3, :3].T + mw[:3, 3]
    lo, hi = world.min(axis=0), world.max(axis=0)
    np.testing.assert_allclose((lo + hi) / 2, CENTRE, atol=0.05)
    np.testing.assert_allclose((hi - lo) / 2, HALF, atol=0.06)     # upright: each side along its own axis
    attrs = obj.data.color_attributes
    assert len(attrs) == 1, [a.name for a in attrs]
    col = np.array([c.color[:3] for c in attrs[0].data])            # linear, as Blender holds colours
    np.testing.assert_allclose(np.median(col, axis=0), RED, atol=0.01)
