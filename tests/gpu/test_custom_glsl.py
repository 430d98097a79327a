"""The custom GLSL node (issue 26, item 3): an expert's 'float sdf(vec3 p, ...)' compiled into the
scene's program in both layouts, its named values in the node's slots (a data edit compiles
nothing, a code edit compiles once), its Lipschitz bound as the step factor, a compile error as
'file:line: message' with the last good frame kept, the code held to one function (no directives,
uniforms or built-ins), and presets that name the values through both paths."""
from __future__ import annotations

import json

import numpy as np
import pytest

from addon.core import catalog, customglsl, reference
from addon.core.errors import PresetError, SDFError, ShaderCompileError
from addon.core.scene import Scene, make_node
from addon.gpu.renderer import program_compiles
from addon.gpu.settings import TraceSettings

BALL = """// a ball, its radius a named value
float sdf(vec3 p, float radius /* 0.5 */, vec3 centre)
{
    return length(p - centre) - radius;
}
"""


@pytest.fixture
def ball_file(tmp_path):
    f = tmp_path / "ball.glsl"
    f.write_text(BALL)
    return f


def _scene(file, **values):
    return Scene(objects=(make_node("Ball", "glsl", {"file": str(file), **values}, location=(0.0, 0.0, 1.0)),
                          make_node("Ground", "plane")))


@pytest.mark.parametrize("layout", ["written", "instanced"])
def test_a_custom_ball_is_the_spheres_field_in_both_layouts(renderer, ball_file, layout):
    settings = TraceSettings(layout=layout)
    custom = _scene(ball_file, radius=0.7, centre=[0.2, 0.0, 0.0])
    sphere = Scene(objects=(make_node("Ball", "sphere", {"radius": 0.7}, location=(0.2, 0.0, 1.0)),
                            make_node("Ground", "plane")))
    rng = np.random.default_rng(1)
    pts = rng.uniform(-2, 2, (500, 3)) + (0, 0, 1)
    got = renderer.evaluate(custom, pts, settings=settings)
    assert np.abs(got - reference.evaluate(sphere, pts)).max() < 1e-4
    a, b = renderer.render(custom, size=(64, 36), settings=settings), renderer.render(sphere, size=(64, 36))
    assert np.array_equal(a.depth < 1e9, b.depth < 1e9)
    assert np.abs(a.depth - b.depth)[a.depth < 1e9].max() < 1e-3


def test_named_values_take_the_slots_and_a_value_edit_compiles_nothing(renderer, ball_file):
    spec = catalog.get("glsl")
    values = spec.validate_params({"file": str(ball_file), "centre": [1, 2, 3]}, "node")
    assert values["f0"] == 0.5 and values["v0"] == (1.0, 2.0, 3.0)        # (the radius's default: its comment)
    renderer.render(_scene(ball_file, radius=0.5), size=(32, 18))
    before = program_compiles()
    renderer.render(_scene(ball_file, radius=0.9, centre=[0.3, 0, 0]), size=(32, 18))
    assert program_compiles() == before
    # new code is a new program, once
    ball_file.write_text(BALL.replace("length(p - centre) - radius", "length(p - centre) - radius * 0.5"))
    renderer.render(_scene(ball_file, radius=0.9), size=(32, 18))
    assert program_compiles() > before
    again = program_compiles()
    renderer.render(_scene(ball_file, radius=0.8), size=(32, 18))
    assert program_compiles() == again
    with pytest.raises(PresetError, match="unknown parameter 'radius2'"):
        spec.validate_params({"file": str(ball_file), "radius2": 1.0}, "node")


def test_the_lipschitz_bound_is_the_step_factor(renderer, ball_file):
    steep = _scene(ball_file, radius=0.7, lipschitz=4.0)
    exact = _scene(ball_file, radius=0.7)
    pts = np.array([[0.0, 0.0, 3.0], [1.5, 0.0, 1.0]])
    np.testing.assert_allclose(renderer.evaluate(steep, pts), renderer.evaluate(exact, pts) / 4.0, rtol=1e-5)
    alone = lambda sc: Scene(objects=sc.objects[:1], camera=sc.camera)          # noqa: E731  (no ground)
    a, b = renderer.render(alone(steep), size=(48, 27)), renderer.render(alone(exact), size=(48, 27))
    assert a.stats.steps_per_pixel > 1.5 * b.stats.steps_per_pixel       # smaller steps, the same picture
    assert np.array_equal(a.depth < 1e9, b.depth < 1e9) and (a.depth < 1e9).any()


def test_a_compile_error_names_the_file_and_line_and_the_last_frame_stays(renderer, ball_file, tmp_path):
    good = renderer.render(_scene(ball_file, radius=0.6), size=(32, 18))
    bad = tmp_path / "bad.glsl"
    bad.write_text("// a typo on line 3\nfloat sdf(vec3 p, float r) {\n    return length(p) - r + oops;\n}\n")
    with pytest.raises(ShaderCompileError) as e:
        renderer.render(_scene(bad), size=(32, 18))
    assert str(e.value).startswith(f"{bad}:3: ") and "oops" in str(e.value)
    again = renderer.render(_scene(ball_file, radius=0.6), size=(32, 18))    # the renderer goes on
    assert np.array_equal(good.rgba, again.rgba)


@pytest.mark.parametrize("code, what", [
    ('#include "x.glsl"\nfloat sdf(vec3 p) { return 1.0; }', ":1: .*preprocessor"),
    ("float sdf(vec3 p) {\n  return 1.0; }\n#define X 1", ":3: .*preprocessor"),
    ("uniform sampler3D t;\nfloat sdf(vec3 p) { return 1.0; }", ":1: .*'uniform'"),
    ("float sdf(vec3 p) { gl_FragDepth = 0.0; return 1.0; }", "built-in 'gl_FragDepth'"),
    ("float sdf(vec3 p) { discard; }", "'discard'"),
    ("float f(vec3 p) { return 1.0; }", "no 'float sdf"),
    ("float sdf(vec3 p, int n) { return 1.0; }", "parameter 'int n'"),
    ("float sdf(float x) { return 1.0; }", "first parameter is the point"),
    ("float sdf(vec3 p, float f0) { return 1.0; }", "name the node itself uses"),
    ("float sdf(vec3 p, float r /* 1 2 */) { return 1.0; }", r"default .* is not 1 number"),
])
def test_the_code_is_one_function_of_the_point(tmp_path, code, what):
    f = tmp_path / "c.glsl"
    f.write_text(code)
    with pytest.raises(SDFError, match=what):
        customglsl.function_of(str(f))


def test_a_comment_mentioning_a_forbidden_word_is_harmless(tmp_path):
    f = tmp_path / "ok.glsl"
    f.write_text("// no uniform here, no #include either\nfloat sdf(vec3 p /* the point */) { return length(p) - 1.0; }")
    fn = customglsl.function_of(str(f))
    assert fn.floats == () and fn.vectors == ()


def test_a_preset_names_the_values_and_renders_through_both_paths(tmp_path, ball_file):
    from addon.core import preset
    from tests.helpers import render_through_both_paths, run_main
    doc = {"format": "sdf-preview-preset", "version": 1, "name": "Custom",
           "camera": {"location": [0, -5, 1.5], "rotation_euler": [1.35, 0, 0]}, "render": {"resolution": [48, 27]},
           "objects": [{"name": "Ball", "kind": "glsl", "params": {"file": "ball.glsl", "radius": 0.8,
                                                                    "extent": [1.5, 1.5, 1.5]},
                        "location": [0, 0, 1]}, {"name": "Ground", "kind": "plane"}]}
    (tmp_path / "custom.json").write_text(json.dumps(doc))
    scene = preset.load(tmp_path / "custom.json")
    assert scene.objects[0].param_dict["f0"] == pytest.approx(0.8)
    saved = json.loads(preset.save(scene, tmp_path / "again.json").read_text())["objects"][0]["params"]
    assert saved == {"file": "ball.glsl", "lipschitz": 1.0, "extent": [1.5, 1.5, 1.5], "radius": pytest.approx(0.8),
                     "centre": [0.0, 0.0, 0.0]}      # (the function's names; its unused slots left out)
    a, b = render_through_both_paths(tmp_path / "again.json", tmp_path)
    assert (a < 1e9).mean() > 0.2 and np.array_equal(a < 1e9, b < 1e9)
    # a compile error on the command line: one line naming the file and line, exit 2
    (tmp_path / "ball.glsl").write_text(BALL.replace("- radius;", "- radius"))
    code, _, err = run_main("render", "--preset", tmp_path / "again.json", "--no-blender", "--out", tmp_path / "x.exr")
    assert code == 2 and f"{tmp_path / 'ball.glsl'}:5: " in err and err.count("\n") == 1
