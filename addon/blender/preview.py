"""The live preview: the image "SDF Preview", refreshed after edits.

In the interface a depsgraph handler notes each edit, and a timer drives the loop of
core/preview_loop.py: whenever the worker thread (which owns the GL context: an EGL
context made current on Blender's main thread would not give Blender its own back) is idle
and something changed, the scene is read on the main thread and handed to it, so a drag
shows a frame each time one is done; while nothing changes, more samples accumulate into
the same image. Exports and one-off refreshes run on that thread too (blender/glthread.py). In
background mode (`blender -b`, the bpy module) there is no GL context to protect and timers do
not run while a script blocks, so preview_toggle and preview_refresh render synchronously.

A failed render (a shader that does not compile, a bad value) is reported in the panel;
the last good preview stays.
"""
from __future__ import annotations

import json
import threading
import time

import bpy
import numpy as np

from ..core.errors import SDFError
from ..gpu.settings import TraceSettings, method_defaults
from . import glthread
from .extract import VIEWPORT, SceneReader, read_scene, viewport_view_matrix
from .glthread import Task, Worker
from .properties import PANEL_SETTINGS

IMAGE_NAME = "SDF Preview"
TIMER_S = 0.01          # the timer's period while a frame is in flight or refinement goes on
IDLE_TIMER_S = 0.1      # and when there is nothing to do (an edit submits from the depsgraph handler)


# ---- settings and sizes ----------------------------------------------------------------

def trace_settings(scene) -> TraceSettings:
    return trace_settings_for(scene, scene.sdf_preview.method)


def trace_settings_for(scene, method: str) -> TraceSettings:
    """The panel's tracer settings with `method` (the panel's own, or one a command names)."""
    p = scene.sdf_preview
    return method_defaults(method).with_(**{setting: getattr(p, prop) for prop, setting in PANEL_SETTINGS.items()})


def preview_size(scene) -> tuple[int, int]:
    r = scene.render
    pct = r.resolution_percentage * scene.sdf_preview.resolution_percentage / 100.0
    return max(1, int(r.resolution_x * pct / 100.0)), max(1, int(r.resolution_y * pct / 100.0))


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
    show_pixels(frame.rgba, frame.width, frame.height, frame.stats.to_dict() if final else None)


def show_pixels(rgba, width: int, height: int, stats: dict | None = None) -> None:
    img = preview_image(width, height)
    img.pixels.foreach_set(np.ascontiguousarray(rgba, dtype=np.float32).ravel())   # bottom row first
    img.update()
    if stats is not None:
        img["sdf_stats"] = json.dumps(stats, default=str)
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


def _image_editors():
    wm = bpy.context.window_manager
    for window in getattr(wm, "windows", []):
        for area in window.screen.areas:
            if area.type == "IMAGE_EDITOR":
                yield area


def show_in_image_editor(context) -> bool:
    """Show the preview as Blender shows a render: in an Image Editor that is open (one already
    showing the preview or a render first), else where the Render preferences' "Display Mode"
    (`render_display_type`) puts a render: a new window, the full screen or the largest area, or
    nowhere. False when there is no interface or nothing was opened."""
    if bpy.app.background or context.window is None:
        return False
    img = bpy.data.images.get(IMAGE_NAME)
    editors = list(_image_editors())
    if editors:
        def rank(area):
            shown = area.spaces.active.image
            return (shown is not None and shown.name == IMAGE_NAME, shown is not None and shown.type == "RENDER_RESULT",
                    area.width * area.height)
        area = max(editors, key=rank)
        area.spaces.active.image = img
        return True
    if context.preferences.view.render_display_type == "NONE":
        return False
    # what Blender does for F11 after a render: it opens the Image Editor per the display mode
    try:
        bpy.ops.render.view_show("INVOKE_DEFAULT")
    except RuntimeError:
        return False
    for area in _image_editors():
        area.spaces.active.image = img
        return True
    return False


# ---- synchronous rendering (background mode) -------------------------------------------

def render_now(scene) -> dict:
    """Render the preview on this thread (background mode) and show it. Returns the stats."""
    settings = trace_settings(scene)
    try:
        model = read_scene(scene, VIEWPORT, view=True)  # a value Blender let through (a NaN) is refused here
        frame = glthread.renderer().render(model, settings, size=preview_size(scene))
    except SDFError as e:
        scene.sdf_preview.last_error = str(e)
        raise
    scene.sdf_preview.last_error = ""
    show_frame(frame)
    return frame.stats


# ---- the live preview (interface) ------------------------------------------------------

class LivePreview:
    """The interface's live preview: the loop of core/preview_loop.py driven by a timer, a worker
    thread for GL, the image written on the main thread. Its state lives here, in the running
    Blender, not in the file: saving and reopening, undo or switching scenes cannot leave it half
    on (load_post stops it, undo_post and a scene switch read the scene afresh).

    `worker_factory` and `clock` are for tests: a stand-in worker and a driven clock."""

    def __init__(self, worker_factory=None, clock=time.perf_counter):
        self.worker_factory = worker_factory
        self.clock = clock
        self.worker = None
        self.loop = None
        self.running = False
        self.error = ""
        self.reader = None
        self.pending: set | None = None          # objects changed since the last capture (None: all)
        self.scene_ptr = None                    # the scene the preview shows (a switch reads afresh)
        self.capture_ms: list[float] = []        # main-thread wall time per capture (the latency benchmark)
        self.capture_cpu_ms: list[float] = []    # and its CPU time
        self.show_ms: list[float] = []           # writing each frame into the image (main thread)
        self.compiling_shown = ""                # what the panel last showed of the GL thread's compiling

    @property
    def device(self) -> str:
        return getattr(self.worker, "device", "") if self.worker is not None else ""

    @property
    def compiling(self) -> str:
        return getattr(self.worker, "compiling", "") if self.worker is not None else ""

    def ensure_worker(self):
        if self.worker is None:
            if self.worker_factory is not None:
                self.worker = self.worker_factory()
            else:
                from .prefs import device_index
                self.worker = Worker(device_index())
        return self.worker

    def start(self) -> None:
        from ..core.preview_loop import PreviewLoop
        from ..core.grids import background_builds
        self.ensure_worker()
        self.reader = SceneReader("viewport")
        background_builds(True)                    # an edited mesh's grid: built aside, the last one shown
        # (a lane of the GL thread: the 3D viewports' previews share it)
        self.loop = PreviewLoop(glthread.lanes_for(self.worker).lane("image"), capture=self.capture, show=self._show,
                                passes=lambda: int(bpy.context.scene.sdf_preview.spp), report=self._report)
        self.running = True
        self.pending = None
        self.edit()

    def edit(self, names=None, redraw: bool = False) -> None:
        """Something the preview shows changed: `names` of the objects, or None (read everything);
        `redraw`: render even if they read the same (a mesh's grid built aside: PreviewLoop.edit)."""
        if not self.running or self.loop is None:
            return
        if names is None or self.pending is None:
            self.pending = None
        else:
            self.pending |= set(names)
        self.loop.edit(self.clock(), redraw)

    def capture(self):
        """Main thread: what the next frame renders (core/preview_loop.py calls it on submit)."""
        t0, c0 = time.perf_counter(), time.thread_time()
        scene = bpy.context.scene
        changed, self.pending = self.pending, set()
        if scene.as_pointer() != self.scene_ptr:
            changed, self.scene_ptr = None, scene.as_pointer()
        view = viewport_view_matrix() if scene.camera is None else None
        try:
            model = self.reader.read(scene, changed, view_matrix=view)
        except Exception:
            self.reader = SceneReader("viewport")    # read everything next time
            self.pending = None
            raise
        out = (model, trace_settings(scene), preview_size(scene))
        self.capture_ms.append((time.perf_counter() - t0) * 1e3)
        self.capture_cpu_ms.append((time.thread_time() - c0) * 1e3)
        return out

    def tick(self):
        """The timer: poll the worker, show what is done, submit what is next. Returns the next interval."""
        if not self.running or self.loop is None:
            return None
        try:
            scene = bpy.context.scene
            if scene is not None and scene.as_pointer() != self.scene_ptr:
                self.edit(None)            # another scene in the window: show that one
            elif self.reader is not None:
                from ..core.grids import grids_ready
                typed, rebuilt = self.reader.text_edits(), self.reader.mesh_users(grids_ready())
                if typed:
                    self.edit(typed)       # a custom node's text block was edited
                if rebuilt:
                    self.edit(rebuilt, redraw=True)   # an edited mesh's new grid was built aside
            self.loop.tick(self.clock())
            if self.compiling != self.compiling_shown:   # the panel says "Compiling" while it lasts
                self.compiling_shown = self.compiling
                _redraw_panels()
        except Exception as e:           # never let the timer die silently: report and go on
            self._report(str(e) if isinstance(e, SDFError) else f"{type(e).__name__}: {e}")
        return TIMER_S if self.loop.submitted is not None or self.loop.pending_work() else IDLE_TIMER_S

    def _show(self, shown, frame) -> None:
        t0 = time.perf_counter()
        stats = shown.stats.to_dict()
        stats["device"] = self.device or stats["device"]
        show_pixels(shown.rgba, frame.width, frame.height, stats)
        self._report("")
        self.show_ms.append((time.perf_counter() - t0) * 1e3)

    def _report(self, message: str) -> None:
        self.error = message
        set_error(bpy.context.scene, message)

    def stop(self, wait: bool = True) -> None:
        from ..core.grids import background_builds
        self.running = False
        self.loop = None
        self.reader = None
        background_builds(False)
        from . import viewport
        glthread.drop_lane("image")           # a frame in flight is not the next start's
        if viewport.active():
            return                            # the 3D viewports' previews still use the GL thread
        self.release_worker(wait)

    def release_worker(self, wait: bool = False) -> None:
        """End the GL thread (when neither the Image Editor's preview nor a viewport's uses it)."""
        if self.worker is not None:
            stop = getattr(self.worker, "stop", None)
            if stop is not None:
                try:
                    stop(wait=wait)
                except TypeError:             # a stand-in worker's stop() takes no wait
                    stop()
            self.worker = None


def _redraw_panels() -> None:
    """The sidebars that show the preview's state (the 3D view's N-panel, the Image Editor's)."""
    for window in getattr(bpy.context.window_manager, "windows", []):
        for area in window.screen.areas:
            if area.type in ("VIEW_3D", "IMAGE_EDITOR"):
                area.tag_redraw()


def set_error(scene, message: str) -> None:
    """The error the panels show for the scene ("" clears it)."""
    try:
        if scene is not None and scene.sdf_preview.last_error != message:
            scene.sdf_preview.last_error = message
    except (AttributeError, ReferenceError):
        pass


live = LivePreview()
_background_on = False      # background mode: the toggle's state (no timer, no thread)


def _timer():
    return live.tick()


def is_live() -> bool:
    return live.running or (bpy.app.background and _background_on)


def start_live() -> None:
    live.start()
    if not bpy.app.timers.is_registered(_timer):
        bpy.app.timers.register(_timer, first_interval=TIMER_S, persistent=True)


def stop_live(wait: bool = True) -> None:
    """Stop the live preview; `wait=False` does not block the interface while a frame finishes (3 s
    at 1080p on a CPU): the GL thread ends after it."""
    if bpy.app.timers.is_registered(_timer):
        bpy.app.timers.unregister(_timer)
    live.stop(wait=wait)


def set_background_live(on: bool) -> None:
    global _background_on
    _background_on = bool(on)


# ---- one-off work on the GL thread (interface) ------------------------------------------

def gl_worker() -> Worker:
    """The GL thread: the live preview's, or one started for this work (it stays for the next)."""
    return live.ensure_worker()


def refresh_task(scene) -> Task:
    """Render the preview once on the GL thread; the task's result is the frame (show it with
    show_frame on the main thread)."""
    model, settings, size = capture_once(scene)
    return gl_worker().run(lambda renderer, task: renderer.render(model, settings, size=size))


def capture_once(scene):
    return read_scene(scene, VIEWPORT, view=True), trace_settings(scene), preview_size(scene)


# ---- handlers ---------------------------------------------------------------------------

_WATCHED = ("Object", "Light", "Camera", "World", "Scene", "Collection")


@bpy.app.handlers.persistent
def on_depsgraph_update(scene, depsgraph):
    """Note what the edit changed (objects by name; anything else: read it all) and submit at once
    if the GL thread is idle; the timer picks the frame up. The 3D viewports' previews get the same
    edits."""
    from . import viewport
    if not live.running and not viewport.active():
        return
    names, other = set(), False
    for update in depsgraph.updates:
        idb = update.id
        kind = type(idb).__name__
        if kind == "Object":
            names.add(idb.original.name if getattr(idb, "original", None) is not None else idb.name)
        elif kind in _WATCHED:
            other = True
    if other:
        # settings, world, camera data, or what is shown (H, a collection's eye or exclusion): the
        # reader checks which objects are shown, and reads the tree from its cache if they are the same
        names.add(SceneReader.SHOWN)
    if not names:
        return
    viewport.edit(names)
    if live.running:
        live.edit(names)
        live.tick()


@bpy.app.handlers.persistent
def on_depsgraph_display(scene, depsgraph):
    """Whether the preview runs or not: an SDF empty whose kind or parameters changed is drawn to
    match (a sphere's radius, a box's size)."""
    from .build import sync_display
    for update in depsgraph.updates:
        idb = update.id
        if type(idb).__name__ == "Object":
            obj = getattr(idb, "original", None) or idb
            if getattr(obj, "sdf", None) is not None:
                sync_display(obj)


_ranges_rendering = 0      # sdf.render_frames in the interface moves the frame itself: the preview waits


def hold_for_range(on: bool) -> None:
    """While a range renders frame by frame on the GL thread, its frame changes are not the
    preview's to render (they would double the GL work); the frame put back at the end is."""
    global _ranges_rendering
    _ranges_rendering = max(0, _ranges_rendering + (1 if on else -1))


@bpy.app.handlers.persistent
def on_frame_change(scene, *_args):
    """The timeline moved (playback, scrubbing, a script's frame_set): the objects that animate are
    read again (camera, lights and world always are). A frame change that comes while a frame is
    rendering is one more edit: the loop renders the newest frame once the GL thread is free, so
    playback drops frames rather than falling behind."""
    from . import viewport
    if not (live.running or viewport.active()) or _ranges_rendering or \
            threading.current_thread() is not threading.main_thread():
        return        # (a render calls frame_change_post from its own thread: bpy is not for that thread)
    from .animation import animated_objects
    names = animated_objects(scene)
    viewport.edit(names)
    if live.running:
        live.edit(names)
        live.tick()


@bpy.app.handlers.persistent
def on_load_post(*_args):
    """A file was opened: its scenes never carry a running preview; stop ours and its thread, and
    forget errors saved with the file (they were about a preview that is not running)."""
    global _ranges_rendering
    from . import viewport
    viewport.turn_all_off()          # the file's viewports are new ones
    stop_live()
    set_background_live(False)
    _ranges_rendering = 0            # a range that was rendering in the interface ended with the file
    for scene in bpy.data.scenes:
        set_error(scene, "")


@bpy.app.handlers.persistent
def on_undo_post(*_args):
    """Undo or redo replaced the data under the preview: read it all again."""
    from . import viewport
    viewport.edit(None)
    if live.running:
        live.edit(None)


_HANDLERS = (("depsgraph_update_post", on_depsgraph_update), ("depsgraph_update_post", on_depsgraph_display),
             ("frame_change_post", on_frame_change), ("load_post", on_load_post),
             ("undo_post", on_undo_post), ("redo_post", on_undo_post))


def register_handlers():
    for name, fn in _HANDLERS:
        handlers = getattr(bpy.app.handlers, name)
        if fn not in handlers:
            handlers.append(fn)


def unregister_handlers():
    for name, fn in _HANDLERS:
        handlers = getattr(bpy.app.handlers, name)
        if fn in handlers:
            handlers.remove(fn)
    from . import viewport
    viewport.turn_all_off(wait=True)
    stop_live()
    glthread.release_renderer()
