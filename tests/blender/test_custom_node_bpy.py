"""A Custom GLSL node in Blender (issue 26, item 3): its code from a text block, its values in the
panel under the function's own names, a text edit read again by the live reader (a text edit sends
no depsgraph update), a compile error in the panel as 'TEXT:LINE: message' with the last good
preview kept, and Save Preset writing the code beside the preset, which renders without Blender."""
from __future__ import annotations

import json

import numpy as np
import pytest

BALL = """float sdf(vec3 p, float radius /* 0.6 */, vec3 centre)
{
    return length(p - centre) - radius;
}
"""


class _Layout:
    """Stands in for a UILayout (headless Blender draws no panels): records the props drawn."""

    def __init__(self, log):
        self.log, self.use_property_split = log, False

    def prop(self, data, name, text=None, **kw):
        self.log.append((name, text))

    def column(self, **kw):
        return self

    row = box = column

    def label(self, text="", **kw):
        self.log.append(("label", text))

    def operator(self, *a, **kw):
        return type("P", (), {})()

    def template_list(self, *a, **kw):
        pass


def _custom_node(bpy, code=BALL):
    text = bpy.data.texts.new("ball.glsl")
    text.from_string(code)
    bpy.ops.sdf.add_primitive(kind="glsl", location=(0, 0, 1))
    node = bpy.context.active_object
    node.sdf.text_block = text
    return node, text


def test_a_text_blocks_code_is_the_nodes_and_its_values_have_their_names(bpy_mod, fresh, renderer):
    bpy = bpy_mod
    from addon.blender import ui
    from addon.blender.extract import read_scene
    node, text = _custom_node(bpy)
    group = node.sdf.params_glsl
    assert (group.f0, group.f1) == pytest.approx((0.8, 8.0))    # (the default file's: the gyroid ball's)
    assert bpy.ops.sdf.custom_defaults() == {"FINISHED"}          # the text's own defaults
    assert group.f0 == pytest.approx(0.6) and group.f1 == 0.0 and tuple(group.v0) == (0.0, 0.0, 0.0)
    group.f0 = 0.5
    bpy.context.view_layer.update()
    model = read_scene(bpy.context.scene)
    (n,) = [o for o in model.objects if o.name == node.name]
    assert n.param_dict["file"].startswith("memory:ball.glsl:") and n.param_dict["f0"] == pytest.approx(0.5)
    d = renderer.evaluate(model, np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 2.0]]))
    assert d == pytest.approx([-0.5, 0.5], abs=1e-5)
    log = []
    panel = type("P", (), {"layout": _Layout(log)})()
    bpy.context.view_layer.objects.active = node
    ui.OBJECT_PT_sdf_node.draw(panel, bpy.context)
    drawn = dict(log)
    assert drawn["f0"] == "Radius" and drawn["v0"] == "Centre" and "f1" not in drawn and "v1" not in drawn
    # a code that does not parse says why in the panel, in place of the values
    text.from_string("float sdf(vec3 p, int n) { return 1.0; }")
    log.clear()
    ui.OBJECT_PT_sdf_node.draw(panel, bpy.context)
    assert any(k == "label" and "parameter 'int n'" in (t or "") for k, t in log)


def test_a_text_edit_is_read_again_and_a_compile_error_keeps_the_last_preview(bpy_mod, fresh):
    bpy = bpy_mod
    from addon.blender.extract import SceneReader
    node, text = _custom_node(bpy)
    bpy.context.view_layer.update()
    reader = SceneReader("viewport")
    before = reader.read(bpy.context.scene)
    assert reader.text_edits() == set()
    text.from_string(BALL.replace("- radius", "- 0.5 * radius"))
    assert reader.text_edits() == {node.name}
    after = reader.read(bpy.context.scene, reader.text_edits())
    file_of = lambda m: next(o for o in m.objects if o.name == node.name).param_dict["file"]   # noqa: E731
    assert file_of(after) != file_of(before) and reader.last_read == 1 and reader.text_edits() == set()
    # the preview: a good frame, then a typo in the text: the panel's error names the text and line
    s = bpy.context.scene
    s.render.resolution_x, s.render.resolution_y, s.render.resolution_percentage = 32, 18, 100
    bpy.ops.sdf.preview_refresh()
    good = json.loads(bpy.data.images["SDF Preview"]["sdf_stats"])
    text.from_string("float sdf(vec3 p, float radius)\n{\n    return length(p) - radius + oops;\n}\n")
    with pytest.raises(RuntimeError, match="ball.glsl:3: "):
        bpy.ops.sdf.preview_refresh()
    assert s.sdf_preview.last_error.startswith("ball.glsl:3: ") and "oops" in s.sdf_preview.last_error
    assert json.loads(bpy.data.images["SDF Preview"]["sdf_stats"]) == good, "the last good preview stays"


def test_save_preset_writes_the_code_beside_it_and_it_renders_without_blender(bpy_mod, fresh, tmp_path):
    bpy = bpy_mod
    node, _text = _custom_node(bpy)
    node.sdf.params_glsl.f0 = 0.7
    out = tmp_path / "custom.json"
    assert bpy.ops.sdf.save_preset(filepath=str(out)) == {"FINISHED"}
    code = tmp_path / f"custom_{node.name.replace(' ', '_')}.glsl"
    assert code.read_text() == BALL
    params = next(o for o in json.loads(out.read_text())["objects"] if o["name"] == node.name)["params"]
    assert params["file"] == code.name and params["radius"] == pytest.approx(0.7) and "f0" not in params
    from tests.helpers import run_main
    rc, _, err = run_main("render", "--preset", out, "--no-blender", "--size", "32x18", "--out", tmp_path / "r.exr")
    assert rc == 0, err
