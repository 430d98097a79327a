"""The live preview's loop, apart from Blender and GL, with a clock a test can drive.

The policy: whenever the worker is idle and something changed, submit the scene as it is
now (the newest edit wins: edits that came while a frame was rendering are one change), so
a drag shows a new frame each time one finishes and never waits on a timer; never more than
one frame in flight; once the frame of the latest edit is shown and nothing changes, refine
it: more samples, each pass at its own sub-pixel position, accumulated into the same image
(its size never changes) up to the panel's sample count. A failure keeps the last good
image and is reported; the loop goes on.

The Blender layer (blender/preview.py) gives it a worker thread that owns the GL context, a
`capture` that reads the scene on the main thread and a `show` that writes the image; a test
gives it a stand-in worker and a clock.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any, Callable, Protocol

import numpy as np


@dataclass(frozen=True)
class Job:
    serial: int            # the edit the frame shows
    pass_index: int        # 0: the first frame after the edit; k: refinement pass k
    passes: int            # passes that make the full-quality image
    payload: Any = None    # what the worker renders (the scene model, settings, size)

    @property
    def sample_center(self) -> tuple[float, float]:
        """This pass's sample position in the pixel: the passes of an n x n grid, in order."""
        return sample_center(self.pass_index, self.passes)


def sample_center(k: int, passes: int) -> tuple[float, float]:
    side = max(1, int(round(math.sqrt(passes))))
    return ((k % side) + 0.5) / side, ((k // side) % side + 0.5) / side


class Worker(Protocol):
    @property
    def idle(self) -> bool: ...

    def submit(self, job: Job) -> None: ...

    def poll(self) -> list[tuple[Job, Any]]:
        """Finished jobs: (job, frame) or (job, an Exception)."""


@dataclass
class Shown:
    """What the image holds: the edit, how many passes are accumulated in it, the pixels."""
    serial: int = -1
    passes: int = 0
    rgba: np.ndarray | None = None
    stats: Any = None                # the latest frame's stats (FrameStats), with accumulated_samples
    at: float = 0.0


def _same(a, b) -> bool:
    """Whether two captures are equal (scene models are frozen dataclasses: the reader hands back
    the nodes an edit did not touch as the same objects, so this is quick)."""
    try:
        return bool(a == b)
    except Exception:                               # (something without a plain equality)
        return False


class PreviewLoop:
    def __init__(self, worker: Worker, capture: Callable[[], Any], show: Callable[[Shown, Any], None],
                 passes: Callable[[], int] = lambda: 1, report: Callable[[str], None] = lambda message: None):
        self.worker = worker
        self.capture = capture          # the scene as it is now (main thread), or raises
        self.show = show                # writes the image (main thread)
        self.passes = passes
        self.report = report
        self.serial = 0                 # the newest edit
        self.submitted: Job | None = None
        self.shown = Shown()
        self.edits: list[float] = []    # when each edit came (for latency measurements)
        self._payload = None
        self._payload_serial = -1       # the edit `_payload` was captured for
        self._shown_ok = False          # the last image was written (show did not raise)
        self._given_up = -1             # an edit whose frame failed: tried again only after the next edit

    def edit(self, now: float, redraw: bool = False) -> None:
        """A new edit. `redraw`: something changed that the capture does not show (a mesh's grid built
        aside, which the same scene model samples): render it even where the capture is the same."""
        self.serial += 1
        self.edits.append(now)
        if redraw:
            self._payload, self._payload_serial = None, -1

    def tick(self, now: float) -> None:
        for job, result in self.worker.poll():
            self.submitted = None
            if isinstance(result, Exception):
                self.report(str(result))            # the last good image stays
                self._given_up = job.serial
                continue
            self._accept(job, result, now)
        if self.submitted is None and self.worker.idle:
            job = self._next_job()
            if job is not None:
                self.submitted = job
                self.worker.submit(job)

    def pending_work(self) -> bool:
        """Something left to show: a newer edit, or passes to accumulate."""
        if self._given_up == self.serial:
            return False
        return self.shown.serial != self.serial or self.shown.passes < max(1, int(self.passes()))

    def _next_job(self) -> Job | None:
        want = max(1, int(self.passes()))
        if self._given_up == self.serial:
            return None
        if self.shown.serial != self.serial:
            try:
                payload = self.capture()
            except Exception as e:                   # a bad value: say so, try again on the next edit
                self.report(str(e))
                self._given_up = self.serial
                return None
            if self.shown.rgba is not None and self.shown.serial == self._payload_serial \
                    and self._given_up < self._payload_serial and self._shown_ok and _same(payload, self._payload):
                # nothing the image shows changed (a click that only selected an object): the
                # image is this edit's, and its samples go on accumulating
                self.shown.serial = self._payload_serial = self.serial
                return Job(self.serial, self.shown.passes, want, self._payload) if self.shown.passes < want else None
            self._payload, self._payload_serial = payload, self.serial
            return Job(self.serial, 0, want, self._payload)
        if self.shown.passes < want:
            return Job(self.serial, self.shown.passes, want, self._payload)
        return None

    def _accept(self, job: Job, frame, now: float) -> None:
        rgba = np.asarray(frame.rgba, dtype=np.float32)
        if job.pass_index == 0 or job.serial != self.shown.serial or self.shown.rgba is None \
                or self.shown.rgba.shape != rgba.shape:
            self.shown = Shown(job.serial, 1, rgba.copy(), copy.copy(frame.stats), now)
        elif job.pass_index == self.shown.passes:
            n = self.shown.passes
            self.shown.rgba = (self.shown.rgba * n + rgba) / (n + 1)
            self.shown.passes = n + 1
            self.shown.stats = copy.copy(frame.stats)
            self.shown.at = now
        else:
            return                                   # a pass of an image that moved on
        self.shown.stats.accumulated_samples = self.shown.passes * frame.stats.spp
        self._shown_ok = False
        self.show(self.shown, frame)
        self._shown_ok = True


class Lanes:
    """One worker shared by several loops (the Image Editor's preview and each 3D viewport's): a
    job's result goes back to the loop that submitted it, and a loop submits only when the worker
    is idle, so there is still never more than one frame in flight."""

    def __init__(self, worker: Worker):
        self.worker = worker
        self._owner: dict[int, str] = {}
        self._inbox: dict[str, list] = {}

    def lane(self, name: str) -> "Lane":
        return Lane(self, name)

    def _collect(self) -> None:
        for job, result in self.worker.poll():
            name = self._owner.pop(id(job), None)
            if name is not None:                     # (a lane that was dropped: its result too)
                self._inbox.setdefault(name, []).append((job, result))

    def drop(self, name: str) -> None:
        self._inbox.pop(name, None)
        for k in [k for k, v in self._owner.items() if v == name]:
            self._owner[k] = None


class Lane:
    """A loop's view of a shared worker (the Worker protocol)."""

    def __init__(self, lanes: Lanes, name: str):
        self.lanes, self.name = lanes, name

    @property
    def idle(self) -> bool:
        return self.lanes.worker.idle

    def submit(self, job: Job) -> None:
        self.lanes._owner[id(job)] = self.name
        self.lanes.worker.submit(job)

    def poll(self) -> list[tuple[Job, Any]]:
        self.lanes._collect()
        return self.lanes._inbox.pop(self.name, [])
