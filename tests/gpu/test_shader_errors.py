"""A broken shader reports shaders/FILE.glsl:LINE: message, not a line of the generated string."""
import pytest

from addon.core.errors import ShaderCompileError
from addon.gpu.shaders import build_source, compile_program


def test_error_maps_to_the_including_file(renderer, tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "broken.glsl").write_text("// a comment\nfloat f(float x) {\n    return x * undefined_y;\n}\n")
    (tmp_path / "main.frag").write_text('#include "lib/broken.glsl"\nout vec4 c;\nvoid main() { c = vec4(f(1.0)); }\n')
    vert = build_source("passes/fullscreen.vert")
    frag = build_source("main.frag", {"FOO": 1}, shader_dir=tmp_path)
    with renderer.ctx, pytest.raises(ShaderCompileError) as e:
        compile_program(renderer.ctx, vert, frag)
    assert str(e.value).startswith("shaders/lib/broken.glsl:3:")
    assert "undefined_y" in str(e.value)


def test_error_in_generated_code_names_it(renderer):
    vert = build_source("passes/fullscreen.vert")
    frag = build_source("passes/probe.frag", {"NODE_XFORM": 0, "NODE_MAT": 4, "DATA_WIDTH": 1024,
                                              "DATA_WIDTH_LOG2": 10, "DATA_UBO": 0, "CHECKER": 0},
                        virtual={"generated/map.glsl": "float map(vec3 p) {\n    return oops;\n}\n"})
    with renderer.ctx, pytest.raises(ShaderCompileError, match=r"^generated/map.glsl:2: .*oops"):
        compile_program(renderer.ctx, vert, frag)
