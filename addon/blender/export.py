"""Export for comparison: the accelerated frame, and on request the ground truth, a FLIP error
map and the metrics, side by side. Every file is written to a temporary file and renamed."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Callable

import numpy as np

from ..core.errors import OutputError
from ..core.fileio import atomic_write_text
from ..core.imagefile import write_frame, write_image
from ..gpu.settings import ground_truth
from ..gpu.sequence import needs_render
from .preview import _renderer, gl_worker, scene_model, trace_settings, trace_settings_for


def check_path(filepath) -> Path:
    path = Path(filepath)
    ext = path.suffix.lower()
    if ext not in (".exr", ".png"):
        raise OutputError(f"{path}: unsupported format '{path.suffix}'; use .exr or .png")
    if not path.parent.is_dir():
        raise OutputError(f"{path}: the folder {path.parent} does not exist")
    return path


def final_render(scene):
    """What a final render of the scene is (Export SDF Render): what a render shows, at the scene's
    output resolution (its render percentage, not the preview's) and the panel's Render Samples."""
    model = scene_model(scene).with_render(spp=int(scene.sdf_preview.render_spp))
    return model, trace_settings(scene), model.render.size


def resolve(filepath) -> Path:
    """A path as Blender means it: `//` is the .blend's folder."""
    import bpy
    return Path(bpy.path.abspath(str(filepath)))


def export_render(scene, filepath, compare: bool = False, progress: Callable[[int], None] = lambda i: None) -> list:
    """Background mode: read the scene and render on this thread."""
    filepath = check_path(resolve(filepath))
    model, settings, size = final_render(scene)
    return export_model(model, settings, size, filepath, compare, _renderer(), progress)


def export_task(scene, filepath, compare: bool = False):
    """The interface: read the scene here (main thread), render and write on the GL thread. Returns
    the task: its progress counts the steps, setting its `cancelled` stops it between steps."""
    filepath = check_path(resolve(filepath))
    model, settings, size = final_render(scene)

    def run(renderer, task):
        return export_model(model, settings, size, filepath, compare, renderer,
                            progress=lambda i: setattr(task, "progress", i), cancelled=task.cancelled.is_set)
    return gl_worker().run(run)


def export_model(model, settings, size, filepath, compare: bool, renderer, progress: Callable[[int], None] = lambda i: None,
                 cancelled: Callable[[], bool] = lambda: False) -> list:
    """Render and write the export from a scene read earlier (no bpy here: the interface runs this on
    its GL thread); `cancelled` is asked between the steps."""
    path = check_path(filepath)
    ext = path.suffix.lower()

    def step(i):
        progress(i)
        if cancelled():
            raise OutputError(f"{path}: export cancelled (what was written stays: {', '.join(map(str, written))})"
                              if written else f"{path}: export cancelled, nothing written")
    written: list = []
    test = renderer.render(model, settings, size=size)
    written.append(write_frame(path, test))
    step(1)
    if not compare:
        return written
    ref = renderer.render(model, ground_truth(), size=size)
    step(2)
    stem = path.with_suffix("")
    written.append(write_frame(Path(f"{stem}_sphere{ext}"), ref))
    from ..eval import metrics
    a, b = metrics.display(ref.rgba), metrics.display(test.rgba)
    mean_flip = metrics.flip(a, b)
    written.append(write_image(Path(f"{stem}_flip.png"), _as_rgba(metrics.flip_error_image(a, b))))
    from ..eval.converged import ConvergedCache, against
    conv = ConvergedCache().rgba(renderer, model, size)
    step(3)
    c_test, c_ref = against(conv, test.rgba), against(conv, ref.rgba)
    result = {"method": test.stats.method, "reference": "sphere", "width": size[0], "height": size[1],
              "converged": {"settings": "sphere, 16 spp, hit threshold 0.01 of the footprint, 4096 steps",
                            "psnr": _finite(c_test["psnr"]), "flip": c_test["flip"],
                            "reference_psnr": _finite(c_ref["psnr"]), "reference_flip": c_ref["flip"],
                            "added_psnr_db": c_ref["psnr"] - c_test["psnr"],
                            "added_flip": (c_test["flip"] - c_ref["flip"]) / max(c_ref["flip"], 1e-12)},
              "psnr": metrics.psnr(a, b), "flip": mean_flip,
              "missed_pixels": int(metrics.missed_surface(ref.depth, test.depth).sum()),
              "steps_per_pixel": test.stats.steps_per_pixel,
              "reference_steps_per_pixel": ref.stats.steps_per_pixel,
              "frame_ms": test.stats.frame_ms, "reference_frame_ms": ref.stats.frame_ms}
    try:
        result["ssim"] = metrics.ssim(a, b)
    except ImportError:
        result["ssim"] = None        # scikit-image is not bundled with the extension
    result["psnr"] = None if result["psnr"] == float("inf") else result["psnr"]
    metrics_path = Path(f"{stem}_metrics.json")
    atomic_write_text(metrics_path, json.dumps(result, indent=2) + "\n")
    written.append(metrics_path)
    progress(4)
    return written


def _finite(v: float):
    return None if v == float("inf") else v


def _as_rgba(display_rgb: np.ndarray) -> np.ndarray:
    """A display-encoded picture as the linear RGBA that write_image encodes again."""
    from ..core.imagefile import srgb_decode
    rgb = srgb_decode(display_rgb)
    return np.concatenate([rgb, np.ones(rgb.shape[:2] + (1,), np.float32)], axis=-1).astype(np.float32)


# ---- frame ranges (sdf.render_frames) ---------------------------------------------------

class FrameRange:
    """A frame range of the scene to render: `filepath` with #### (Blender's `//` for the .blend's
    folder works; missing folders are made, as Blender's render output does), `frames` as
    core/frames.py reads them ("" for the scene's range and step), `method` ("" for the panel's),
    `spp` (0 for the scene's). Renders at the scene's render resolution with the panel's settings.
    The scene's current frame is put back when the range is done."""

    def __init__(self, scene, filepath: str, frames: str = "", method: str = "", spp: int = 0,
                 overwrite: bool = False):
        import bpy

        from ..core.frames import frame_path, parse_frames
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
        if spp not in (0, 1, 4, 16):
            raise OutputError(f"spp {spp} is not one of 1, 4, 16 (or 0 for the scene's)")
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
        from .headless import posed
        model = posed(self.scene, f)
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
            from ..core.frames import frame_path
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
