"""The shared values reach the GPU as the float32 (or int) Python means: a shader writes each
#define it got from addon/core/constants.py, and the frame reads them back."""
from __future__ import annotations

import math

import numpy as np

from addon.core.constants import (CONE_MARGIN, FAR, MAX_PREPASS_SHADOW_LIGHTS, NO_HIT_DEPTH, PIXEL_HALF_DIAGONAL,
                                  LightType, TraceStatus)
from addon.gpu.shaders import build_source, compile_program

VALUES = {"SDF_FAR": FAR, "SDF_NO_HIT_DEPTH": NO_HIT_DEPTH, "SDF_PI": math.pi,
          "SDF_PIXEL_HALF_DIAGONAL": PIXEL_HALF_DIAGONAL, "SDF_CONE_MARGIN": CONE_MARGIN,
          "SDF_MAX_PREPASS_SHADOW_LIGHTS": MAX_PREPASS_SHADOW_LIGHTS,
          **{f"SDF_LIGHT_{t.name}": int(t) for t in LightType}, **{f"SDF_TRACE_{s.name}": int(s) for s in TraceStatus}}


def test_the_shaders_get_pythons_values(renderer, tmp_path):
    names = list(VALUES)
    # pixel x holds the value of names[x]; ints as floats (small, so exact)
    body = "\n".join(f"    if (x == {i}) v = float({n});" for i, n in enumerate(names))
    (tmp_path / "values.frag").write_text(
        f"out vec4 c;\nvoid main() {{\n    int x = int(gl_FragCoord.x);\n    float v = -1.0;\n{body}\n"
        f"    c = vec4(v, 0.0, 0.0, 1.0);\n}}\n")
    ctx = renderer.ctx
    with ctx:
        prog = compile_program(ctx, build_source("passes/fullscreen.vert"), build_source("values.frag", shader_dir=tmp_path))
        tex = ctx.texture((len(names), 1), 4, dtype="f4")
        fbo = ctx.framebuffer(color_attachments=[tex])
        vao = ctx.vertex_array(prog, [])
        try:
            fbo.use()
            vao.render(mode=ctx.TRIANGLES, vertices=3)
            got = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(-1, 4)[:, 0]
        finally:
            vao.release(); fbo.release(); tex.release(); prog.release()
    assert {n: got[i] for i, n in enumerate(names)} == {n: np.float32(v) for n, v in VALUES.items()}
