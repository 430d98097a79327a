"""The preview drawn in the 3D viewport, from that viewport's own view (issue 25, item 1).

A toggle per viewport (off by default): each viewport that has it on gets its own loop of
core/preview_loop.py on the preview's GL thread (a lane of it: core/preview_loop.Lanes), tracing
the scene from the viewport's view (core/viewcam.py: perspective, orthographic, the camera view
with its zoom and offset) at the region's size. A view change triggers no depsgraph update, so the
draw callback compares the view with the last one and hands a new one to the loop (the newest
wins, as edits do); while the view moves the frame is traced at MOVING_FRACTION of the region's
size and scaled up, and once it has been still for STILL_S it is traced at full size and its
samples accumulate. The frame is drawn by a SpaceView3D draw handler (POST_VIEW, so it works
outside Rendered mode): colour and depth uploaded as GPUTextures and drawn with a shader from
`gpu.shader.create_from_info` (the path that works on OpenGL, Vulkan and Metal) that writes the
viewport's depth, so meshes, the grid and the overlays interleave with the SDF by depth.

In `blender -b` and the bpy module there is no drawing (`gpu` refuses: "GPU functions for drawing
are not available in background mode"): the view maths are core/viewcam.py's and are tested
without a window, the loop logic here with a stand-in worker (tests/blender/test_viewport_bpy.py);
the drawing itself (draw_frame, _shader) runs in Blender's interface, and in background mode where
bpy can open an offscreen context (bpy 5.3's gpu.init(): the 5.3 tier of `make matrix` tests it).
"""
from __future__ import annotations

import dataclasses
import time

import bpy
import numpy as np

from ..core.preview_loop import PreviewLoop
from ..core.viewcam import scaled_size, view_camera, window_depth

MOVING_FRACTION = 0.25     # of the region's size, while the view moves
STILL_S = 0.3              # a view unchanged this long is still: full size, samples accumulate
TIMER_S = 0.02


class ViewState:
    """One viewport's preview: its view, its loop and what it draws."""

    def __init__(self, key: int, lane, clock=time.perf_counter):
        from .extract import SceneReader
        self.key = key
        self.clock = clock
        self.view = None                  # (view matrix, window matrix, width, height), rows as tuples
        self.moved_at = -1e9
        self.moving = False
        self.reader = SceneReader("viewport")
        self.pending: set | None = None   # objects changed since the last capture (None: all)
        self.colour: np.ndarray | None = None
        self.depth: np.ndarray | None = None      # the viewport's [0, 1] depth per pixel
        self.serial_drawn = -1
        self.uploaded = None              # (GPUTexture colour, GPUTexture depth, serial) in the interface
        self.error = ""
        self.loop = PreviewLoop(lane, capture=self.capture, show=self._show,
                                passes=lambda: int(bpy.context.scene.sdf_preview.spp), report=self._report)

    # the draw callback's half: a view change is an edit
    def view_changed(self, view) -> bool:
        if view == self.view:
            return False
        self.view = view
        self.moved_at = self.clock()
        self.moving = True
        self.loop.edit(self.moved_at)
        return True

    def edit(self, names=None) -> None:
        if names is None or self.pending is None:
            self.pending = None
        else:
            self.pending |= set(names)
        self.loop.edit(self.clock())

    # the timer's half
    def tick(self) -> None:
        now = self.clock()
        if self.moving and now - self.moved_at >= STILL_S:
            self.moving = False
            self.loop.edit(now)           # still: trace again at full size and accumulate
        self.loop.tick(now)

    def capture(self):
        """Main thread: the scene from this viewport's view, at the size the view's motion allows."""
        from .preview import trace_settings
        if self.view is None:
            raise RuntimeError("the viewport's view is not known yet (it is read when the viewport draws)")
        scene = bpy.context.scene
        changed, self.pending = self.pending, set()
        try:
            model = self.reader.read(scene, changed)
        except Exception:
            from .extract import SceneReader
            self.reader, self.pending = SceneReader("viewport"), None
            raise
        view_matrix, window_matrix, w, h = self.view
        cam, dm = view_camera(view_matrix, window_matrix)
        size = scaled_size(w, h, MOVING_FRACTION if self.moving else 1.0)
        return dataclasses.replace(model, camera=cam), trace_settings(scene), size, dm

    def _show(self, shown, frame) -> None:
        dm = self.loop._payload[3]
        self.colour = shown.rgba
        self.depth = window_depth(frame.depth, dm).astype(np.float32)
        self.serial_drawn = (shown.serial, shown.passes)
        self.error = ""
        _tag_redraw(self.key)

    def _report(self, message: str) -> None:
        self.error = message
        _tag_redraw(self.key)


# ---- the viewports that have it on ---------------------------------------------------------

_views: dict[int, ViewState] = {}
_draw_handle = None
_shader_cache = None


def active() -> bool:
    return bool(_views)


def is_on(space) -> bool:
    return space is not None and space.as_pointer() in _views


def lanes():
    """The lanes of the preview's GL thread (the Image Editor's preview uses one too)."""
    from .glthread import lanes_for
    from .preview import live
    return lanes_for(live.ensure_worker())


def last_error(space) -> str:
    """What went wrong in this viewport's preview ("" when nothing did, or it is off)."""
    st = _views.get(space.as_pointer()) if space is not None else None
    return st.error if st is not None else ""


def turn_on(space, clock=time.perf_counter) -> ViewState:
    key = space.as_pointer()
    if key not in _views:
        _views[key] = ViewState(key, lanes().lane(f"view {key}"), clock)
    _ensure_running()
    return _views[key]


def turn_off(space) -> None:
    key = space.as_pointer()
    st = _views.pop(key, None)
    if st is not None:
        from .glthread import drop_lane
        drop_lane(f"view {key}")
    if not _views:
        _stop_running()


def turn_all_off(wait: bool = False) -> None:
    for key in list(_views):
        st = _views.pop(key)
        from .glthread import drop_lane
        drop_lane(f"view {st.key}")
    _stop_running(wait)


def edit(names=None) -> None:
    """An edit of the scene (the depsgraph handler's names, None: everything) for every viewport."""
    for st in _views.values():
        st.edit(names)


def _ensure_running() -> None:
    global _draw_handle
    if not bpy.app.background and _draw_handle is None:
        _draw_handle = bpy.types.SpaceView3D.draw_handler_add(_draw, (), "WINDOW", "POST_VIEW")
    if not bpy.app.timers.is_registered(_timer):
        bpy.app.timers.register(_timer, first_interval=TIMER_S, persistent=True)


def _stop_running(wait: bool = False) -> None:
    global _draw_handle
    if _draw_handle is not None:
        bpy.types.SpaceView3D.draw_handler_remove(_draw_handle, "WINDOW")
        _draw_handle = None
    if bpy.app.timers.is_registered(_timer):
        bpy.app.timers.unregister(_timer)
    from .preview import live
    if not live.running:
        live.release_worker(wait)


def tick_all() -> None:
    for st in list(_views.values()):
        try:
            st.tick()
        except Exception as e:            # never let the timer die silently
            st._report(f"{type(e).__name__}: {e}")


def _timer():
    if not _views:
        return None
    tick_all()
    return TIMER_S


def region_view(rv3d, region) -> tuple:
    """What a viewport's picture depends on: its view and window matrices and its size."""
    return (tuple(tuple(float(v) for v in row) for row in rv3d.view_matrix),
            tuple(tuple(float(v) for v in row) for row in rv3d.window_matrix),
            int(region.width), int(region.height))


def _tag_redraw(key: int) -> None:
    for window in getattr(bpy.context.window_manager, "windows", []):
        for area in window.screen.areas:
            if area.type == "VIEW_3D" and area.spaces.active.as_pointer() == key:
                area.tag_redraw()


# ---- drawing (Blender's interface only) ------------------------------------------------------

def _draw() -> None:
    context = bpy.context
    space, rv3d, region = context.space_data, context.region_data, context.region
    if space is None or rv3d is None or region is None:
        return
    st = _views.get(space.as_pointer())
    if st is None:
        return
    st.view_changed(region_view(rv3d, region))
    if st.colour is not None:
        draw_frame(st)


FRAGMENT = """
float to_display(float c) {   // linear to sRGB, as the preview image and the PNG export show it
    return c <= 0.0031308 ? 12.92 * c : 1.055 * pow(c, 1.0 / 2.4) - 0.055;
}
void main() {
    vec4 t = texture(frameTex, uv);   // rgb: linear colour, a: the viewport's depth
    float d = t.a;
    if (d >= 1.0) {
        discard;              // nothing hit: the viewport's own background, grid and objects show
    }
    gl_FragDepth = d;
    vec3 c = max(t.rgb, vec3(0.0));
    fragColor = vec4(to_display(c.r), to_display(c.g), to_display(c.b), 1.0);
}
"""

VERTEX = """
void main() {
    uv = pos * 0.5 + 0.5;
    gl_Position = vec4(pos, 0.0, 1.0);
}
"""


# What create_from_info declares for the sources above (its OpenGL form): the same declarations let
# the tests compile the sources with moderngl, where bpy cannot draw
DECLARATIONS = {
    "vertex": "in vec2 pos;\nsmooth out vec2 uv;\n",
    "fragment": "smooth in vec2 uv;\nuniform sampler2D frameTex;\nlayout(location = 0) out vec4 fragColor;\n",
}


def shader_info():
    """The draw shader's description (gpu.types.GPUShaderCreateInfo: buildable without drawing)."""
    import gpu
    info = gpu.types.GPUShaderCreateInfo()
    iface = gpu.types.GPUStageInterfaceInfo("sdf_viewport_preview")
    iface.smooth("VEC2", "uv")
    info.vertex_in(0, "VEC2", "pos")
    info.vertex_out(iface)
    # one texture, colour and depth together: with two, uniform_sampler bound the second texture to
    # both samplers here (bpy 5.3, OpenGL), and one binding is one thing that cannot go wrong
    info.sampler(0, "FLOAT_2D", "frameTex")
    info.fragment_out(0, "VEC4", "fragColor")
    if hasattr(info, "depth_write"):          # (Blender 4.2 has no depth_write: OpenGL needs none)
        info.depth_write("ANY")
    info.vertex_source(VERTEX)
    info.fragment_source(FRAGMENT)
    return info, iface


def _shader():
    global _shader_cache
    if _shader_cache is None:
        import gpu
        from gpu_extras.batch import batch_for_shader
        info, iface = shader_info()
        shader = gpu.shader.create_from_info(info)
        # (a strip: fans are deprecated on Vulkan and Metal)
        batch = batch_for_shader(shader, "TRI_STRIP", {"pos": ((-1, -1), (1, -1), (-1, 1), (1, 1))})
        _shader_cache = (shader, batch, info, iface)     # (the infos live as long as the shader)
    return _shader_cache[:2]


def frame_texels(colour: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """What the draw shader samples: linear rgb and the viewport's depth in alpha, bottom row first."""
    out = np.empty(colour.shape[:2] + (4,), np.float32)
    out[..., :3] = colour[..., :3]
    out[..., 3] = depth
    return out


def texture(st: ViewState):
    """The frame as one GPUTexture (colour and depth), uploaded once per frame shown."""
    import gpu
    if st.uploaded is not None and st.uploaded[1] == st.serial_drawn:
        return st.uploaded[0]
    h, w = st.colour.shape[:2]
    texels = frame_texels(st.colour, st.depth)
    tex = gpu.types.GPUTexture((w, h), format="RGBA32F", data=gpu.types.Buffer("FLOAT", w * h * 4, texels.ravel()))
    st.uploaded = (tex, st.serial_drawn)
    return tex


class DrawnFrame:
    """A frame to draw without a viewport's loop (what draw_frame reads of a ViewState): the offscreen
    checks and the docs' picture."""

    def __init__(self, colour, depth):
        self.colour, self.depth, self.serial_drawn, self.uploaded = colour, depth, (0, 1), None


def draw_frame(st: ViewState) -> None:
    import gpu
    shader, batch = _shader()
    tex = texture(st)
    gpu.state.depth_test_set("LESS_EQUAL")
    gpu.state.depth_mask_set(True)
    shader.bind()
    shader.uniform_sampler("frameTex", tex)
    batch.draw(shader)
    gpu.state.depth_mask_set(False)
    gpu.state.depth_test_set("NONE")
