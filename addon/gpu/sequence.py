"""Frame ranges: one image per frame, Blender's `####` naming, the frame's stats beside it.

A frame whose image exists is skipped unless `overwrite` is asked for, so a range that was
interrupted (a killed job, a farm task that timed out) renders only its missing frames when it is
started again. Each frame's stats JSON is written before its image and both go to a temporary
file that is renamed, so an image on disk is always whole and always has its stats: the image's
presence is the frame's "done".
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ..core.fileio import atomic_write_text, remove_stale_temporaries
from ..core.frames import format_frames, frame_path
from ..core.imagefile import write_frame


def stats_path_for(image: Path) -> Path:
    """Where a frame's stats go: beside its image, `frame_0007.exr` -> `frame_0007.json`."""
    return image.with_suffix(".json")


@dataclass
class Sequence:
    rendered: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)      # their image was there already
    written: list[Path] = field(default_factory=list)     # images and stats, in the order written
    seconds: float = 0.0

    def summary(self) -> str:
        done = rendered_text(self.rendered)
        if self.skipped:
            done += f", skipped {len(self.skipped)} that exist ({format_frames(self.skipped)}; --overwrite renders them again)"
        return done + f" in {self.seconds:.2f} s"


def rendered_text(frames) -> str:
    """`rendered 3 frames (1-5:2)`: how many, and which."""
    n = len(frames)
    return f"rendered {n} frame{'s' * (n != 1)}" + (f" ({format_frames(frames)})" if n else "")


def render_sequence(frames, pattern, pose: Callable[[int], object], settings, renderer, size=None,
                    overwrite: bool = False, stats_pattern=None, log: Callable[[str], None] = lambda line: None,
                    cancelled: Callable[[], bool] = lambda: False,
                    saved: Callable[[Path], None] = lambda image: None) -> Sequence:
    """Render `frames` of the scene that `pose(frame)` gives (the scene model at that frame) to
    `pattern` (`####` is the frame number); the stats beside each image, or to `stats_pattern`."""
    seq = Sequence()
    t0 = time.perf_counter()
    for f in frames:
        if cancelled():
            break
        if not needs_render(pattern, f, overwrite):
            seq.skipped.append(f)
            log(f"frame {f}: {frame_path(pattern, f)} exists, skipped")
            continue
        seq.written += render_frame(f, pose(f), pattern, settings, renderer, size, stats_pattern, log)
        seq.rendered.append(f)
        saved(seq.written[-1])
    seq.seconds = time.perf_counter() - t0
    return seq


def render_frame(f: int, model, pattern, settings, renderer, size=None, stats_pattern=None,
                 log: Callable[[str], None] = lambda line: None) -> list[Path]:
    """One frame of a range: render the posed scene, write its stats, then its image."""
    image = frame_path(pattern, f)
    frame = renderer.render(model, settings, size=size)
    frame.stats.frame = f
    stats = frame_path(stats_pattern, f) if stats_pattern is not None else stats_path_for(image)
    for path in (image, stats):
        remove_stale_temporaries(path)       # a killed run's half-written files of this frame
    written = [atomic_write_text(stats, frame.stats_json() + "\n"), write_frame(image, frame)]
    st = frame.stats
    log(f"frame {f}: {st.method} {st.width}x{st.height} spp {st.spp}, {st.frame_ms:.1f} ms, "
        f"{st.steps_per_pixel:.2f} steps/px -> {image}")
    return written


def needs_render(pattern, f: int, overwrite: bool) -> bool:
    return overwrite or not frame_path(pattern, f).exists()
