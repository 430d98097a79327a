"""Shader sources without a GL context: #include cycles, a #version the loader adds, a missing
file, each named by file and line (the compile errors themselves: tests/gpu/test_shader_errors.py)."""
import pytest

from addon.core.errors import ShaderCompileError
from addon.gpu.shaders import build_source


def test_include_guards(tmp_path):
    (tmp_path / "a.glsl").write_text('#include "b.glsl"\n')
    (tmp_path / "b.glsl").write_text('#include "a.glsl"\n')
    with pytest.raises(ShaderCompileError, match="include cycle"):
        build_source("a.glsl", shader_dir=tmp_path)
    (tmp_path / "v.glsl").write_text("#version 330\n")
    with pytest.raises(ShaderCompileError, match="shaders/v.glsl:1: #version is added by the loader"):
        build_source("v.glsl", shader_dir=tmp_path)
    with pytest.raises(ShaderCompileError, match="shaders/missing.glsl: shader file not found"):
        build_source("missing.glsl", shader_dir=tmp_path)
