"""The live preview: the image "SDF Preview", refreshed after edits.

In the interface a depsgraph handler marks the preview dirty, a timer coalesces bursts of
edits, extracts the scene on the main thread and hands it to a worker thread that owns
the GL context (an EGL context made current on Blender's main thread would not give
Blender its own back); the timer then writes the finished pixels into the image: first a
quick low-resolution frame, then the full one. In background mode (`blender -b`, the bpy
module) there is no GL context to protect and timers do not run while a script blocks,
so preview_toggle and preview_refresh render synchronously on the calling thread.

A failed render (a shader that does not compile, a bad value) is reported in the panel;
the last good preview stays.
"""
from __future__ import annotations

import json
import queue
import threading
import time
from dataclasses import dataclass

import bpy

from ..core.errors import SDFError
from ..core.scene import Scene
from ..gpu.settings import TraceSettings, method_defaults
from .extract import extract_scene

IMAGE_NAME = "SDF Preview"
DEBOUNCE_S = 0.08                 # edits closer together than this make one refresh
TIMER_S = 0.03
QUICK_DIVISOR = 4                 # the first, quick frame of a refresh: a quarter of the size


# ---- settings and sizes ----------------------------------------------------------------

def trace_settings(scene) -> TraceSettings:
    p = scene.sdf_preview
    base = method_defaults(p.method)
    return base.with_(lowres_factor=p.lowres_factor, scale_factor=p.scale_factor, early_eps=p.early_eps,
                      head_start=p.head_start_mode)


def preview_size(scene) -> tuple[int, int]:
    r = scene.render
    pct = r.resolution_percentage * scene.sdf_preview.resolution_percentage / 100.0
    return max(1, int(r.resolution_x * pct / 100.0)), max(1, int(r.resolution_y * pct / 100.0))


def viewport_view_matrix():
    """The first 3D viewport's view matrix (the camera when the scene has none), in the interface."""
    wm = bpy.context.window_manager
    for window in getattr(wm, "windows", []):
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                rv3d = area.spaces.active.region_3d
                return [list(row) for row in rv3d.view_matrix]
    return None


def scene_model(scene) -> Scene:
    view = viewport_view_matrix() if scene.camera is None and not bpy.app.background else None
    return extract_scene(scene, view_matrix=view)


# ---- the image --------------------------------------------------------------------------

def preview_image(width: int, height: int):
    img = bpy.data.images.get(IMAGE_NAME)
    if img is None:
        img = bpy.data.images.new(IMAGE_NAME, width, height, alpha=True, float_buffer=True)
    if img.colorspace_settings.name != "Linear Rec.709":
        img.colorspace_settings.name = "Linear Rec.709"
    if tuple(img.size) != (width, height):
        # a generated image is rebuilt from its generated size whenever it reloads (a colour
        # space change does that), so resize that rather than the current buffer
        img.generated_width, img.generated_height = width, height
    return img


def show_frame(frame, final: bool = True) -> None:
    """Main thread only: the frame's pixels and stats into the preview image."""
    img = preview_image(frame.width, frame.height)
    img.pixels.foreach_set(frame.rgba.ravel())     # bottom row first, as Blender images are
    img.update()
    if final:
        img["sdf_stats"] = json.dumps(frame.stats, default=str)
    for window in getattr(bpy.context.window_manager, "windows", []):
        for area in window.screen.areas:
            if area.type == "IMAGE_EDITOR":
                area.tag_redraw()


def last_stats() -> dict | None:
    img = bpy.data.images.get(IMAGE_NAME)
    if img is None or "sdf_stats" not in img:
        return None
    try:
        return json.loads(img["sdf_stats"])
    except (TypeError, ValueError):
        return None


def show_in_image_editor(context) -> bool:
    """Show the preview in an Image Editor, opening one if none is open. False when there is no UI."""
    if bpy.app.background or context.window is None:
        return False
    img = bpy.data.images.get(IMAGE_NAME)
    for area in context.screen.areas:
        if area.type == "IMAGE_EDITOR":
            area.spaces.active.image = img
            return True
    # none open: turn the largest area that is not a 3D viewport into one, or else open a window
    candidates = [a for a in context.screen.areas if a.type not in ("VIEW_3D", "PROPERTIES", "OUTLINER")]
    if candidates:
        area = max(candidates, key=lambda a: a.width * a.height)
    else:
        bpy.ops.wm.window_new()
        area = bpy.context.window_manager.windows[-1].screen.areas[0]
    area.type = "IMAGE_EDITOR"
    area.spaces.active.image = img
    return True


# ---- synchronous rendering (background mode) -------------------------------------------

_sync_renderer = None


def _renderer():
    global _sync_renderer
    if _sync_renderer is None:
        from ..gpu.renderer import Renderer
        _sync_renderer = Renderer()
    return _sync_renderer


def render_now(scene) -> dict:
    """Render the preview on this thread (background mode) and show it. Returns the stats."""
    settings = trace_settings(scene)
    model = scene_model(scene)
    try:
        frame = _renderer().render(model, settings, size=preview_size(scene))
    except SDFError as e:
        scene.sdf_preview.last_error = str(e)
        raise
    scene.sdf_preview.last_error = ""
    show_frame(frame)
    return frame.stats


def release_sync_renderer():
    global _sync_renderer
    if _sync_renderer is not None:
        _sync_renderer.release()
        _sync_renderer = None


# ---- the live preview (interface) ------------------------------------------------------

@dataclass
class _Request:
    serial: int
    model: Scene
    settings: TraceSettings
    size: tuple[int, int]


class Worker:
    """A thread that owns a GL context and renders the latest request; results go to a queue."""

    def __init__(self):
        self.requests: queue.Queue = queue.Queue()
        self.results: queue.Queue = queue.Queue()
        self.thread = threading.Thread(target=self._run, name="sdf-preview", daemon=True)
        self.thread.start()

    def submit(self, req: _Request) -> None:
        # only the newest request matters: drop the ones not started yet
        try:
            while True:
                self.requests.get_nowait()
        except queue.Empty:
            pass
        self.requests.put(req)

    def stop(self) -> None:
        self.requests.put(None)
        self.thread.join(timeout=5.0)

    def _run(self):
        from ..gpu.renderer import Renderer
        try:
            renderer = Renderer()
        except SDFError as e:
            self.results.put(("error", -1, str(e)))
            return
        try:
            while True:
                req = self.requests.get()
                if req is None:
                    break
                try:
                    w, h = req.size
                    quick = (max(1, w // QUICK_DIVISOR), max(1, h // QUICK_DIVISOR))
                    if quick != req.size:
                        self.results.put(("quick", req.serial, renderer.render(req.model, req.settings, size=quick)))
                    if not self.requests.empty():
                        continue            # already outdated: start on the newer one
                    self.results.put(("final", req.serial, renderer.render(req.model, req.settings, size=req.size)))
                except SDFError as e:
                    self.results.put(("error", req.serial, str(e)))
                except Exception as e:  # a bug must not kill the preview thread silently
                    self.results.put(("error", req.serial, f"{type(e).__name__}: {e}"))
        finally:
            renderer.release()


class LivePreview:
    def __init__(self):
        self.worker: Worker | None = None
        self.dirty_since: float | None = None
        self.serial = 0
        self.shown = 0

    def mark_dirty(self):
        self.dirty_since = time.perf_counter()

    def tick(self):
        scene = bpy.context.scene
        if scene is None or not scene.sdf_preview.live:
            return None
        if self.worker is None:
            self.worker = Worker()
        now = time.perf_counter()
        if self.dirty_since is not None and now - self.dirty_since >= DEBOUNCE_S:
            self.dirty_since = None
            try:
                self.serial += 1
                self.worker.submit(_Request(self.serial, scene_model(scene), trace_settings(scene),
                                            preview_size(scene)))
            except SDFError as e:
                scene.sdf_preview.last_error = str(e)
        while True:
            try:
                kind, serial, payload = self.worker.results.get_nowait()
            except queue.Empty:
                break
            if kind == "error":
                scene.sdf_preview.last_error = payload          # the last good image stays
            elif serial >= self.shown:
                self.shown = serial
                show_frame(payload, final=(kind == "final"))
                if kind == "final":
                    scene.sdf_preview.last_error = ""
        return TIMER_S

    def stop(self):
        if self.worker is not None:
            self.worker.stop()
            self.worker = None


live = LivePreview()


def _timer():
    return live.tick()


def start_live(scene) -> None:
    scene.sdf_preview.live = True
    live.mark_dirty()
    if not bpy.app.timers.is_registered(_timer):
        bpy.app.timers.register(_timer, first_interval=TIMER_S)


def stop_live(scene) -> None:
    scene.sdf_preview.live = False
    if bpy.app.timers.is_registered(_timer):
        bpy.app.timers.unregister(_timer)
    live.stop()


@bpy.app.handlers.persistent
def on_depsgraph_update(scene, depsgraph):
    """Mark the preview dirty when anything it shows changed; the timer does the work."""
    if not scene.sdf_preview.live:
        return
    for update in depsgraph.updates:
        idb = update.id
        if isinstance(idb, (bpy.types.Object, bpy.types.Light, bpy.types.Camera, bpy.types.World,
                            bpy.types.Scene)):
            live.mark_dirty()
            return


def register_handlers():
    if on_depsgraph_update not in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.append(on_depsgraph_update)


def unregister_handlers():
    if on_depsgraph_update in bpy.app.handlers.depsgraph_update_post:
        bpy.app.handlers.depsgraph_update_post.remove(on_depsgraph_update)
    if bpy.app.timers.is_registered(_timer):
        bpy.app.timers.unregister(_timer)
    live.stop()
    release_sync_renderer()
