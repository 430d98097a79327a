"""The 3D viewport's preview without a window (issue 25, item 1): `gpu` cannot draw in background
mode here (checked below), so the drawing itself runs only in Blender's interface; what the draw
callback hands the loop, the loop's frames from each viewport's own view, the small frames while
the view moves and the full-size accumulating ones once it is still, the depth the shader writes,
and the shader's description are tested with the real renderer."""
from __future__ import annotations

import numpy as np
import pytest

from tests.helpers import Clock, DrivenWorker

W, H = 96, 54


class RendererWorker(DrivenWorker):
    """The GL thread's stand-in: each job rendered by the real renderer, done after `frame_time`
    seconds of the driven clock."""

    def __init__(self, clock, renderer, frame_time=0.05):
        super().__init__(clock, frame_time)
        self.renderer = renderer

    def render(self, job):
        from addon.blender.glthread import render_pass
        return render_pass(self.renderer, job)


def _perspective(n=0.1, f=100.0, half_w=0.36, half_h=0.2025):
    l, r, b, t = -half_w * n, half_w * n, -half_h * n, half_h * n
    return ((2 * n / (r - l), 0, (r + l) / (r - l), 0), (0, 2 * n / (t - b), (t + b) / (t - b), 0),
            (0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)), (0, 0, -1, 0))


def _view(location, rotation):
    from addon.core.mathutil import affine_inverse, trs_matrix
    v = affine_inverse(trs_matrix(location, rotation, (1, 1, 1)))
    return tuple(tuple(float(x) for x in row) for row in v), _perspective(), W, H


def _run(clock, states, until):
    while clock.t < until:
        for st in states:
            st.tick()
        clock.t = round(clock.t + 0.01, 6)


def test_each_viewport_traces_its_own_view_small_while_moving_then_full_and_accumulating(bpy_mod, fresh, renderer):
    bpy = bpy_mod
    from addon.blender import viewport
    from addon.core.preview_loop import Lanes
    from addon.core.viewcam import view_camera
    bpy.ops.sdf.add_primitive(kind="sphere", location=(0, 0, 1))
    bpy.ops.sdf.add_primitive(kind="plane", location=(0, 0, 0))
    fresh.sdf_preview.spp = "4"
    clock = Clock()
    lanes = Lanes(RendererWorker(clock, renderer))
    front = viewport.ViewState(1, lanes.lane("front"), clock)
    side = viewport.ViewState(2, lanes.lane("side"), clock)
    assert front.view_changed(_view((0, -6, 1.5), (1.4, 0, 0))) and side.view_changed(_view((6, 0, 1.5), (1.4, 0, 1.5708)))
    assert not front.view_changed(front.view), "the same view is no edit"
    _run(clock, (front, side), 0.2)                      # moving: frames at a quarter of the region
    assert front.colour is not None and front.colour.shape[:2] == (round(H / 4), round(W / 4))
    _run(clock, (front, side), 3.0)                      # still: full size, the samples accumulated
    for st in (front, side):
        assert st.colour.shape[:2] == (H, W) and st.loop.shown.passes == 4
        cam, _dm = view_camera(*st.view[:2])
        assert st.loop._payload[0].camera == cam
        hit = st.depth < 1.0
        assert 0.1 < hit.mean() < 1.0 and (st.depth[hit] > 0).all()
    assert not np.array_equal(front.depth, side.depth), "each viewport its own view"
    # an edit of the scene reaches every viewport: a new frame from each
    before = (front.serial_drawn, side.serial_drawn)
    bpy.data.objects["Sphere"].location = (1.0, 0, 1)
    for st in (front, side):
        st.edit({"Sphere"})
    _run(clock, (front, side), 4.0)
    assert (front.serial_drawn, side.serial_drawn) != before


def test_the_draw_shader_writes_the_viewports_depth_and_is_built_from_create_info(bpy_mod):
    from addon.blender import viewport
    info, _iface = viewport.shader_info()
    assert "gl_FragDepth = d" in viewport.FRAGMENT and "discard" in viewport.FRAGMENT
    assert type(info).__name__ == "GPUShaderCreateInfo"


def _in_own_process(*args) -> dict | str:
    """Run a drawing check in a process of its own (Blender's GPU context must stay current on the
    thread that made it, where this process's moderngl contexts come and go)."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path
    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": str(root)}
    r = subprocess.run([sys.executable, *args], cwd=root, capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1]) if args[0] != "-m" else r.stdout


def _can_init_gpu() -> bool:
    import gpu
    return hasattr(gpu, "init")


def test_background_mode_draws_only_where_gpu_init_opens_a_context(bpy_mod, fresh):
    import gpu
    if not hasattr(gpu, "init"):
        with pytest.raises(SystemError, match="not available in background mode"):
            gpu.types.GPUOffScreen(8, 8)
    with pytest.raises(RuntimeError, match="draws in Blender's interface"):
        bpy_mod.ops.sdf.viewport_preview_toggle()


def test_the_viewport_draw_code_composites_by_depth(bpy_mod):
    """The add-on's own drawing code (the create_from_info shader, the GPUTexture, draw_frame) into
    an offscreen framebuffer, over a grey "mesh" quad at depth 0.5: the SDF's pixels nearer than it
    cover it, those behind it and those that hit nothing leave it (tests/blender/gpu_draw_check.py).
    Runs where bpy can draw without a window (bpy 5.3's gpu.init: the 5.3 tier of `make matrix`)."""
    if not _can_init_gpu():
        pytest.skip(f"bpy {bpy_mod.app.version_string} cannot draw in background mode (no gpu.init); "
                    "bpy 5.3 in `make matrix` runs this")
    got = _in_own_process("tests/blender/gpu_draw_check.py")
    if "skip" in got:
        pytest.skip(got["skip"])
    np.testing.assert_allclose(got["front"], (1.0, 0.0, 0.0), atol=2e-3)        # in front: the SDF
    np.testing.assert_allclose(got["behind"], (0.5, 0.5, 0.5), atol=2e-3)       # behind: the mesh
    np.testing.assert_allclose(got["nothing"], (0.5, 0.5, 0.5), atol=2e-3)      # nothing hit: the mesh


def test_the_viewport_picture_script_makes_its_picture(bpy_mod, tmp_path):
    if not _can_init_gpu():
        pytest.skip(f"bpy {bpy_mod.app.version_string} cannot draw in background mode (no gpu.init)")
    out = tmp_path / "v.png"
    _in_own_process("-m", "addon.blender.studies.viewport_shot", "--out", str(out), "--size", "96x54")
    from addon.core.imagefile import read_image
    img = read_image(out)
    assert img["rgb"].shape[:2] == (54, 96) and img["rgb"].std() > 0.02


def test_the_draw_shaders_sources_compile_and_write_depth_and_display_colour(renderer):
    """The sources the viewport's shader is built from, with the declarations create_from_info adds,
    compiled and run by a real GL (moderngl, EGL): a hit pixel gets its depth and its colour in
    display (sRGB) encoding, a pixel with nothing hit is discarded (the viewport's own shows)."""
    import moderngl
    from addon.blender import viewport
    ctx = renderer.ctx
    with ctx:
        prog = ctx.program(vertex_shader="#version 330\n" + viewport.DECLARATIONS["vertex"] + viewport.VERTEX,
                           fragment_shader="#version 330\n" + viewport.DECLARATIONS["fragment"] + viewport.FRAGMENT)
        texels = viewport.frame_texels(np.array([[[0.5, 0.25, 0.0, 1.0], [1.0, 1.0, 1.0, 1.0]]], np.float32),
                                       np.array([[0.25, 1.0]], np.float32))
        frame = ctx.texture((2, 1), 4, texels.tobytes(), dtype="f4")
        frame.filter = (moderngl.NEAREST, moderngl.NEAREST)
        frame.use(0)
        prog["frameTex"].value = 0
        out = ctx.texture((2, 1), 4, dtype="f4")
        zbuf = ctx.depth_texture((2, 1))
        fbo = ctx.framebuffer([out], zbuf)
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=0.75)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<="
        vbo = ctx.buffer(np.array([-1, -1, 1, -1, -1, 1, 1, 1], np.float32).tobytes())
        vao = ctx.vertex_array(prog, [(vbo, "2f", "pos")])
        vao.render(moderngl.TRIANGLE_STRIP)
        rgba = np.frombuffer(out.read(), np.float32).reshape(2, 4)
        z = np.frombuffer(zbuf.read(), np.float32)
        ctx.disable(moderngl.DEPTH_TEST)
        for o in (vao, vbo, fbo, zbuf, out, frame, prog):
            o.release()
    srgb = lambda c: 1.055 * c ** (1 / 2.4) - 0.055
    np.testing.assert_allclose(rgba[0], (srgb(0.5), srgb(0.25), 0.0, 1.0), atol=1e-5)
    assert z[0] == pytest.approx(0.25, abs=1e-6)
    np.testing.assert_array_equal(rgba[1], (0, 0, 0, 0))         # discarded: what was there stays
    assert z[1] == pytest.approx(0.75, abs=1e-6)
