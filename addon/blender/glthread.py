"""Where the add-on's GL work runs. In the interface: on one thread that owns a GL context (an EGL
context made current on Blender's main thread would not give Blender its own back), which takes
the live preview's passes and one-off tasks (an export, a refresh, a bake, a frame of a range);
an operator waits for a task modally (GLTask). In background mode (`blender -b`, the bpy module)
there is no Blender GL context to protect and timers do not run while a script blocks: the work
runs at once on the calling thread, with the process's one `renderer()`."""
from __future__ import annotations

import queue
import threading
import time

from ..core.errors import SDFError


# ---- background mode: the calling thread -----------------------------------------------------

_sync_renderer = None


def renderer():
    """The renderer of background mode, made on first use and kept for the process."""
    global _sync_renderer
    if _sync_renderer is None:
        from ..gpu.renderer import Renderer
        _sync_renderer = Renderer()
    return _sync_renderer


def release_renderer() -> None:
    global _sync_renderer
    if _sync_renderer is not None:
        _sync_renderer.release()
        _sync_renderer = None


# ---- the interface: the GL thread ------------------------------------------------------------

class Task:
    """Work for the GL thread that the caller waits on (an export, a one-off refresh)."""

    def __init__(self, fn):
        self.fn = fn
        self.done = threading.Event()
        self.result = None
        self.error: BaseException | None = None
        self.cancelled = threading.Event()
        self.progress = 0
        self.thread = ""                 # the thread it ran on (the GL thread's name)


class Worker:
    """The thread that owns a GL context and does every GL call the interface makes: the preview's
    frames (core/preview_loop.py's worker: idle, submit, poll) and tasks (export, refresh), so
    Blender's own GL context on the main thread is never touched."""

    THREAD_NAME = "sdf-preview-gl"

    def __init__(self, device_index: int = 0):
        self.requests: queue.Queue = queue.Queue()
        self.results: queue.Queue = queue.Queue()
        self._busy = False
        self.device = ""
        self.renderer = None                    # the GL thread's (read on the main thread: its compiling state)
        self.device_index = device_index        # read on the main thread: bpy is not thread-safe
        self.started = threading.Event()
        self.thread = threading.Thread(target=self._run, name=self.THREAD_NAME, daemon=True)
        self.thread.start()

    @property
    def idle(self) -> bool:
        return not self._busy and self.requests.empty()

    def submit(self, job) -> None:
        self._busy = True
        self.requests.put(job)

    def run(self, fn) -> Task:
        """Run fn(renderer, task) on the GL thread; the returned task says when it is done."""
        task = Task(fn)
        self.requests.put(task)
        return task

    def poll(self) -> list:
        out = []
        try:
            while True:
                out.append(self.results.get_nowait())
        except queue.Empty:
            pass
        return out

    @property
    def compiling(self) -> str:
        """The pass the GL thread compiles now, or "" (a plain attribute read: safe from the main thread)."""
        r = self.renderer
        return r.compiling if r is not None else ""

    def stop(self, wait: bool = True) -> None:
        """End the GL thread after what it is doing; `wait=False` (Stop Preview in the interface)
        returns at once and lets a frame in flight finish on its own (its result is dropped)."""
        self.requests.put(None)
        if wait:
            self.thread.join(timeout=10.0)

    def _run(self):
        from ..gpu.renderer import Renderer
        try:
            renderer = Renderer(device_index=self.device_index)
            self.device = renderer.device
            self.renderer = renderer
        except BaseException as e:       # no GL: every request fails with the reason
            renderer, failure = None, e
        self.started.set()
        try:
            while True:
                req = self.requests.get()
                if req is None:
                    break
                if isinstance(req, Task):
                    req.thread = threading.current_thread().name
                    try:
                        if renderer is None:
                            raise failure
                        req.result = req.fn(renderer, req)
                    except BaseException as e:
                        req.error = e
                    finally:
                        req.done.set()
                    continue
                try:
                    if renderer is None:
                        raise failure
                    self.results.put((req, render_pass(renderer, req)))
                except Exception as e:   # a failed frame (or a bug) is reported; the thread goes on
                    self.results.put((req, e if isinstance(e, SDFError) else RuntimeError(f"{type(e).__name__}: {e}")))
                finally:
                    self._busy = False
        finally:
            if renderer is not None:
                renderer.release()


def render_pass(renderer, job):
    """One pass of the preview: the job's edit at one sample per pixel, at its place in the grid of the
    panel's samples; refinement passes reuse the pre-pass of the first."""
    model, settings, size = job.payload[:3]       # (a viewport's payload also holds its depth map)
    from ..core.grids import publish_grids
    publish_grids()                                # (grids of edited meshes built meanwhile: next read)
    side = max(1, int(round(job.passes ** 0.5)))
    t0 = time.perf_counter()
    frame = renderer.render(model.with_render(spp=1), settings, size=size, sample_center=job.sample_center,
                            filter_side=side, reuse_passes=job.pass_index > 0)
    frame.stats.call_ms = round((time.perf_counter() - t0) * 1e3, 3)    # with read-back and stats
    return frame


# the thread's lanes (core/preview_loop.Lanes): the Image Editor's preview has one, each 3D viewport
# that draws the preview another; made again for a new thread
_lanes = None


def lanes_for(worker):
    global _lanes
    from ..core.preview_loop import Lanes
    if _lanes is None or _lanes.worker is not worker:
        _lanes = Lanes(worker)
    return _lanes


def drop_lane(name: str) -> None:
    """A preview that stopped: its frame in flight is not the next start's."""
    if _lanes is not None:
        _lanes.drop(name)


class GLTask:
    """An operator's wait for a task on the GL thread: modal, with a progress bar while it runs, Esc
    to cancel (where the task can stop between steps); the interface stays live meanwhile. The
    operator says what the result means in `finished`."""

    _task = None
    _timer = None
    _steps = 1

    def wait_modal(self, context, task, steps: int = 1):
        self._task, self._steps = task, steps
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.05, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0, steps)
        return {"RUNNING_MODAL"}

    def wait_modal_again(self, context, task):
        """The operator's next task (a second stage), under its modal handler (already there)."""
        wm = context.window_manager
        self._task = task
        self._timer = wm.event_timer_add(0.05, window=context.window)
        wm.progress_begin(0, self._steps)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        task = self._task
        if event.type == "ESC" and event.value == "PRESS":
            task.cancelled.set()
            return {"RUNNING_MODAL"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        wm = context.window_manager
        wm.progress_update(min(task.progress, self._steps))
        if not task.done.is_set():
            return {"RUNNING_MODAL"}
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        return self.finished(context, task)

    def finished(self, context, task):
        raise NotImplementedError
