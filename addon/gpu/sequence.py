"""Frame ranges: one image per frame, Blender's `####` naming, the frame's stats beside it.

A frame whose image is there, whole, with its stats is skipped unless `overwrite` is asked for, so a
range that was interrupted (a killed job, a farm task that timed out) renders only its missing frames
when it is started again. Each frame's stats JSON is written before its image and both go to a
verified temporary file that is renamed, so an image on disk is whole and has its stats: the image's
presence is the frame's "done" (an image cut short by an older version counts as missing).

Two processes may render into one folder (two farm tasks given overlapping ranges): a process claims
a frame with a lock file (`.NAME.lock`, created exclusively, holding "host pid") before rendering it;
a frame another live process has claimed is left to it, and a dead process's claim is taken over.
"""
from __future__ import annotations

import contextlib
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from ..core.fileio import atomic_write_text, host_name, owner_gone, remove_stale_temporaries
from ..core.frame_range import format_frames, frame_path
from ..core.imagefile import write_frame


def stats_path_for(image: Path) -> Path:
    """Where a frame's stats go: beside its image, `frame_0007.exr` -> `frame_0007.json`."""
    return image.with_suffix(".json")


@dataclass
class Sequence:
    rendered: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)      # their image was there already
    busy: list[int] = field(default_factory=list)         # another live process was writing them
    written: list[Path] = field(default_factory=list)     # images and stats, in the order written
    seconds: float = 0.0

    def summary(self) -> str:
        done = rendered_text(self.rendered)
        if self.skipped:
            done += f", skipped {len(self.skipped)} that exist ({format_frames(self.skipped)}; --overwrite renders them again)"
        if self.busy:
            done += (f", left {len(self.busy)} that another process is writing ({format_frames(self.busy)}; "
                     "run again once it is done to check them)")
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
        if not needs_render(pattern, f, overwrite, stats_pattern):
            FrameClaim(frame_path(pattern, f)).remove_if_stale()   # a run killed just after writing it
            seq.skipped.append(f)
            log(f"frame {f}: {frame_path(pattern, f)} exists, skipped")
            continue
        with claimed(frame_path(pattern, f)) as mine:
            if not mine:
                seq.busy.append(f)
                log(f"frame {f}: another process is writing {frame_path(pattern, f)}, left to it")
                continue
            if not needs_render(pattern, f, overwrite, stats_pattern):
                # another process wrote it and let it go between the check above and the claim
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


def needs_render(pattern, f: int, overwrite: bool, stats_pattern=None) -> bool:
    """Whether frame f is to be rendered: asked to overwrite, or its image is not there whole with
    its stats."""
    if overwrite:
        return True
    image = frame_path(pattern, f)
    stats = frame_path(stats_pattern, f) if stats_pattern is not None else stats_path_for(image)
    return not frame_is_whole(image, stats)


def frame_is_whole(image: Path, stats: Path) -> bool:
    """The image is there and reads back whole, and its stats JSON is there and parses."""
    image, stats = Path(image), Path(stats)
    if not image.is_file() or not stats.is_file():
        return False
    try:
        json.loads(stats.read_text(encoding="utf-8"))
        from ..core.imagefile import read_image
        read_image(image)
    except Exception:
        return False
    return True


def lock_path(image: Path) -> Path:
    image = Path(image)
    return image.with_name(f".{image.name}.lock")


class FrameClaim:
    """An exclusive claim on one output file, for the time it is rendered and written."""

    def __init__(self, image: Path):
        self.path = lock_path(image)
        self.held = False

    def acquire(self) -> bool:
        """The claim is written whole to a temporary and then linked to its name (atomic, and it
        fails where the name exists): a process killed while claiming never leaves an empty claim,
        which no one could tell from one being written and which would keep the frame for a minute."""
        from ..core.fileio import remove_stale_temporaries, temporary_name
        remove_stale_temporaries(self.path)        # a killed claimer's temporary
        for _ in range(2):
            tmp = self.path.with_name(temporary_name(self.path))
            try:                             # (the temporary goes whatever ends the claim: SIGTERM too)
                try:
                    tmp.write_text(f"{host_name()} {os.getpid()}\n")
                except OSError:
                    return True              # a folder that takes no lock files: render without one
                os.link(tmp, self.path)
            except FileExistsError:
                if not self._stale():
                    return False
                with contextlib.suppress(OSError):
                    self.path.unlink()       # a dead process's claim: take it over
                continue
            except OSError:                  # no hard links here: create it exclusively instead
                try:
                    fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
                except FileExistsError:
                    if not self._stale():
                        return False
                    with contextlib.suppress(OSError):
                        self.path.unlink()
                    continue
                except OSError:
                    return True
                with os.fdopen(fd, "w") as fh:
                    fh.write(f"{host_name()} {os.getpid()}\n")
            finally:
                with contextlib.suppress(OSError):
                    tmp.unlink()
            self.held = True
            return True
        return False

    def _stale(self) -> bool:
        try:
            text = self.path.read_text().split()
            age = time.time() - self.path.stat().st_mtime
        except OSError:
            return True
        if len(text) != 2 or not text[1].isdigit():
            return owner_gone(None, 0, age)
        return owner_gone(text[0], int(text[1]), age)

    def remove_if_stale(self) -> None:
        """Remove the claim a dead process left (it was killed between writing the frame and
        letting it go); a live process's claim stays."""
        from ..core.fileio import remove_stale_temporaries
        remove_stale_temporaries(self.path)
        if self.path.exists() and self._stale():
            with contextlib.suppress(OSError):
                self.path.unlink()

    def release(self) -> None:
        if self.held:
            with contextlib.suppress(OSError):
                self.path.unlink()
            self.held = False


@contextlib.contextmanager
def claimed(image: Path):
    """`with claimed(path) as mine:` mine is False where another live process is writing path."""
    claim = FrameClaim(image)
    mine = claim.acquire()
    try:
        yield mine
    finally:
        claim.release()
