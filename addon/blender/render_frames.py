"""A frame range of the scene rendered to files (the operator sdf.render_frames): each frame posed
by Blender and read on the main thread, rendered and written with its stats (gpu/sequence.py), in
background mode all at once on this thread, in the interface a frame at a time on the GL thread."""
from __future__ import annotations

from pathlib import Path

from ..core.errors import OutputError
from ..core.scene import SPP_CHOICES
from ..core.frame_range import frame_path, parse_frames
from ..gpu.sequence import needs_render
from .export import check_path
from .extract import read_scene
from .preview import trace_settings_for


class FrameRange:
    """A frame range of the scene to render: `filepath` with #### (Blender's `//` for the .blend's
    folder works; missing folders are made, as Blender's render output does), `frames` as
    core/frame_range.py reads them ("" for the scene's range and step), `method` ("" for the panel's),
    `spp` (0 for the scene's). Renders at the scene's render resolution with the panel's settings.
    The scene's current frame is put back when the range is done."""

    def __init__(self, scene, filepath: str, frames: str = "", method: str = "", spp: int = 0,
                 overwrite: bool = False):
        import bpy

        from ..gpu import methods
        self.scene = scene
        pattern = Path(bpy.path.abspath(filepath))
        if pattern.suffix.lower() not in (".exr", ".png"):
            raise OutputError(f"{pattern}: unsupported format '{pattern.suffix}'; use .exr or .png")
        frame_path(pattern, 0)                        # the #### check, with the line that says how
        self.frames = parse_frames(frames, "frames") if frames else \
            tuple(range(scene.frame_start, scene.frame_end + 1, max(1, scene.frame_step)))
        if method and method not in methods.available():
            raise OutputError(f"method '{method}' is not one of {', '.join(methods.available())}")
        if spp != 0 and spp not in SPP_CHOICES:
            raise OutputError(f"spp {spp} is not one of {', '.join(map(str, SPP_CHOICES))} (or 0 for the scene's)")
        self.pattern = check_path(_made_folder(pattern))    # made once everything else is checked
        self.settings = trace_settings_for(scene, method or scene.sdf_preview.method)
        self.spp, self.overwrite = spp, overwrite
        self.current = scene.frame_current
        self.todo = [f for f in self.frames if needs_render(self.pattern, f, overwrite)]
        self.skipped = [f for f in self.frames if f not in self.todo]
        from ..gpu.sequence import FrameClaim
        for f in self.skipped:                    # a killed run's claim on a frame it had finished
            FrameClaim(frame_path(self.pattern, f)).remove_if_stale()

    def pose(self, f: int):
        model = read_scene(self.scene, frame=f)
        return model.with_render(spp=self.spp) if self.spp else model

    def restore(self) -> None:
        if self.scene.frame_current != self.current:
            self.scene.frame_set(self.current)

    def run(self, renderer, log=print):
        """Background mode: every frame on this thread. Each image written is also announced as
        Blender's render does (`Saved: '...'`), the line render farm workers (Flamenco's) watch."""
        from ..gpu.sequence import render_sequence
        try:
            return render_sequence(self.frames, self.pattern, self.pose, self.settings, renderer,
                                   overwrite=self.overwrite, log=log, saved=lambda image: log(f"Saved: '{image}'"))
        finally:
            self.restore()


class FrameRangeTask:
    """The interface's way through a range: `step()`, called from the operator's timer on the main
    thread, poses the next frame there (bpy is not thread-safe) and hands it to the GL thread,
    which renders and writes it; one frame in flight. `stop()` (Esc) ends the range after the frame
    in hand. A failure ends it too; the frames written before it stay."""

    def __init__(self, job: FrameRange, worker):
        self.job, self.worker = job, worker
        self.queue = list(job.todo)
        self.done: list[int] = []
        self.busy: list[int] = []             # another live process was writing them
        self.task = None
        self.error: BaseException | None = None
        self.stopped = False
        self._held = False

    def step(self) -> bool:
        """One tick: collect the frame in flight, start the next. True when the range is over."""
        from ..gpu.sequence import render_frame
        if self.task is not None:
            if not self.task.done.is_set():
                return False
            task, self.task = self.task, None
            if task.error is not None:
                self.error = task.error
                return self.end()
            f, mine = task.result
            (self.done if mine else self.busy).append(f)
        if not self.queue or self.stopped:
            return self.end()
        if not self._held:
            from . import preview
            preview.hold_for_range(True)
            self._held = True
        f = self.queue.pop(0)
        job = self.job
        try:
            model = job.pose(f)
        except Exception as e:            # a bad value at this frame: say so, keep what is written
            self.error = e
            return self.end()
        def render(renderer, task):
            from ..gpu.sequence import claimed
            with claimed(frame_path(job.pattern, f)) as mine:
                if not mine:
                    return f, False          # another process is writing it: left to it
                render_frame(f, model, job.pattern, job.settings, renderer)
            return f, True
        self.task = self.worker.run(render)
        return False

    def stop(self) -> None:
        self.stopped = True

    def end(self) -> bool:
        """The range is over (done, failed, stopped, or Blender ended the operator): the preview
        follows the timeline again and the scene's frame is put back."""
        if self._held:
            from . import preview
            preview.hold_for_range(False)
            self._held = False
        try:
            self.job.restore()
        except ReferenceError:            # the scene went with a file that was loaded meanwhile
            pass
        return True

    def summary(self) -> str:
        from ..gpu.sequence import rendered_text
        if self.error is not None:
            return f"{self.error} (frames written before it stay)"
        msg = rendered_text(self.done).capitalize()
        if self.job.skipped:
            msg += f", skipped {len(self.job.skipped)} that exist"
        if self.busy:
            msg += f", left {len(self.busy)} that another process is writing"
        if self.queue:
            msg += f", stopped with {len(self.queue)} left"
        return msg


def _made_folder(path: Path) -> Path:
    if path.suffix.lower() in (".exr", ".png") and not path.parent.is_dir():
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OutputError(f"{path}: cannot make the folder {path.parent}: {e.strerror}") from None
    return path
