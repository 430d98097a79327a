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
        from addon.blender.preview import render_pass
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


def test_background_mode_cannot_draw_so_the_toggle_says_so(bpy_mod, fresh):
    import gpu
    with pytest.raises(SystemError, match="not available in background mode"):
        gpu.types.GPUOffScreen(8, 8)
    with pytest.raises(RuntimeError, match="draws in Blender's interface"):
        bpy_mod.ops.sdf.viewport_preview_toggle()
