"""The live preview's loop with a driven clock and a stand-in worker that takes a fixed time per
frame: frames while dragging, the last edit shown promptly, refinement while idle into an image
whose size never changes, errors that keep the last image."""
from dataclasses import dataclass

import numpy as np
import pytest

from addon.core.preview_loop import PreviewLoop, sample_center
from addon.gpu.frame import FrameStats
from tests.helpers import Clock, DrivenWorker

TICK = 0.01          # the timer's period (the Blender timer runs at this rate)
SIZE = (8, 6)


@dataclass
class FakeFrame:
    rgba: np.ndarray
    stats: FrameStats


class StandInWorker(DrivenWorker):
    """Renders one job at a time in `frame_time` seconds of the driven clock."""

    def __init__(self, clock, frame_time):
        super().__init__(clock, frame_time)
        self.fail = False

    def render(self, job):
        if self.fail:
            return RuntimeError("shaders/x.glsl:1: broken")
        # a frame whose pixels say which edit and which sample position it is
        value = job.payload["value"] + job.sample_center[0]
        return FakeFrame(np.full((SIZE[1], SIZE[0], 4), value, np.float32), FrameStats("stand-in", SIZE[0], SIZE[1], 1))


def make_loop(frame_time, passes=1):
    clock = Clock()
    worker = StandInWorker(clock, frame_time)
    scene = {"value": 0.0}
    shown = []
    errors = []
    loop = PreviewLoop(worker, capture=lambda: dict(scene), passes=lambda: passes,
                       show=lambda s, frame: shown.append((clock(), s.serial, s.passes, s.rgba.copy())),
                       report=errors.append)
    return clock, worker, scene, loop, shown, errors


def play_drag(clock, scene, loop, duration=2.0, every=0.03, settle=1.0):
    """Edits every `every` seconds for `duration`, ticks every TICK, then `settle` seconds idle."""
    next_edit, last_edit = 0.0, None
    while clock.t < duration + settle:
        if clock.t <= duration and clock.t >= next_edit - 1e-9:
            scene["value"] = round(clock.t, 3)
            loop.edit(clock.t)
            last_edit = clock.t
            next_edit += every
        loop.tick(clock.t)
        clock.t = round(clock.t + TICK, 6)
    return last_edit


@pytest.mark.parametrize("frame_time", [0.02, 0.05, 0.1, 0.25])
def test_a_drag_shows_a_frame_per_frame_time_and_the_last_edit_promptly(frame_time):
    clock, worker, scene, loop, shown, errors = make_loop(frame_time)
    last_edit = play_drag(clock, scene, loop)
    during = [s for s in shown if s[0] <= 2.0]
    # at least one frame per frame time (and the tick the result waits for) while dragging
    assert len(during) >= int(2.0 / (frame_time + TICK)) - 1
    final_serial = loop.serial
    t_final = min(t for t, serial, *_ in shown if serial == final_serial)
    # the last edit's frame: one frame time and a tick after the worker is free; it is free at
    # once when frames are quicker than the edits, else after the frame in flight at the last edit
    in_flight = [t for t, job in worker.submitted if t <= last_edit and t + frame_time > last_edit]
    free_at = in_flight[0] + frame_time if in_flight else last_edit
    assert t_final <= free_at + frame_time + 2 * TICK + 1e-9
    if frame_time < 0.03:
        assert t_final <= last_edit + frame_time + 2 * TICK + 1e-9
    assert not errors


def test_the_newest_edit_wins_and_only_one_frame_is_in_flight():
    clock, worker, scene, loop, shown, _ = make_loop(frame_time=0.1)
    play_drag(clock, scene, loop, duration=0.5, every=0.01, settle=0.3)
    # each job renders the scene as it was when the worker became free, never a stale queue
    values = [job.payload["value"] for _, job in worker.submitted]
    assert values == sorted(values) and len(values) <= 0.8 / 0.1 + 1
    assert shown[-1][1] == loop.serial


def test_idle_refinement_accumulates_samples_into_an_image_of_one_size():
    clock, worker, scene, loop, shown, _ = make_loop(frame_time=0.02, passes=16)
    scene["value"] = 1.0
    loop.edit(0.0)
    for _ in range(200):
        loop.tick(clock.t)
        clock.t += TICK
    assert [s[2] for s in shown] == list(range(1, 17))              # one more sample each pass, up to 16
    assert {s[3].shape for s in shown} == {(SIZE[1], SIZE[0], 4)}   # the image never changes size
    # the accumulated image is the mean of the 16 sample positions (a 4 x 4 grid in the pixel)
    centres = [sample_center(k, 16)[0] for k in range(16)]
    assert np.allclose(shown[-1][3], 1.0 + np.mean(centres), atol=1e-6)
    assert len({sample_center(k, 16) for k in range(16)}) == 16
    # an edit starts over from one sample
    scene["value"] = 2.0
    loop.edit(clock.t)
    for _ in range(3):
        loop.tick(clock.t)
        clock.t += TICK
    assert shown[-1][2] == 1 and np.allclose(shown[-1][3], 2.0 + centres[0])


def test_a_failed_frame_keeps_the_last_image_and_the_loop_goes_on():
    clock, worker, scene, loop, shown, errors = make_loop(frame_time=0.02)
    loop.edit(0.0)
    for _ in range(5):
        loop.tick(clock.t)
        clock.t += TICK
    good = len(shown)
    worker.fail = True
    scene["value"] = 1.0                      # (an edit that changes nothing shown renders nothing)
    loop.edit(clock.t)
    for _ in range(5):
        loop.tick(clock.t)
        clock.t += TICK
    assert len(shown) == good and errors == ["shaders/x.glsl:1: broken"]
    worker.fail = False
    scene["value"] = 2.0
    loop.edit(clock.t)
    for _ in range(5):
        loop.tick(clock.t)
        clock.t += TICK
    assert len(shown) == good + 1


def test_a_scene_that_cannot_be_read_is_reported_once_until_the_next_edit():
    clock, worker, scene, loop, shown, errors = make_loop(frame_time=0.02)

    def broken():
        raise ValueError("node 'x': radius must be finite")
    loop.capture = broken
    loop.edit(0.0)
    for _ in range(10):
        loop.tick(clock.t)
        clock.t += TICK
    assert errors == ["node 'x': radius must be finite"] and not worker.submitted


def test_an_edit_that_changes_nothing_shown_keeps_accumulating():
    """Issue 25, item 6: a click that only selects an object is a depsgraph update, and it restarted
    the accumulation; a capture equal to the last one keeps the image and its samples."""
    clock, worker, scene, loop, shown, errors = make_loop(frame_time=0.05, passes=4)
    loop.edit(clock.t)
    while clock.t < 1.0:
        loop.tick(clock.t)
        clock.t = round(clock.t + TICK, 6)
    assert shown[-1][2] == 4
    count = len(shown)
    loop.edit(clock.t)                       # a selection: the scene reads the same
    while clock.t < 2.0:
        loop.tick(clock.t)
        clock.t = round(clock.t + TICK, 6)
    assert len(shown) == count and loop.shown.passes == 4 and not loop.pending_work()
    scene["value"] = 5.0                     # a real edit starts again
    loop.edit(clock.t)
    while clock.t < 3.0:
        loop.tick(clock.t)
        clock.t = round(clock.t + TICK, 6)
    assert shown[count][2] == 1 and shown[-1][2] == 4 and shown[-1][3].min() >= 5.0


def test_loops_sharing_one_worker_get_their_own_frames():
    """The Image Editor's preview and two viewports share the GL thread (issue 25, item 1): each
    loop gets the frames of its own jobs, one frame in flight in all."""
    from addon.core.preview_loop import Lanes
    clock = Clock()
    worker = StandInWorker(clock, 0.05)
    lanes = Lanes(worker)
    scenes = {name: {"value": float(i)} for i, name in enumerate(("image", "view 1", "view 2"))}
    shown = {name: [] for name in scenes}
    loops = {name: PreviewLoop(lanes.lane(name), capture=lambda n=name: dict(scenes[n]), passes=lambda: 2,
                               show=lambda s, frame, n=name: shown[n].append(float(s.rgba.min())))
             for name in scenes}
    for loop in loops.values():
        loop.edit(clock.t)
    while clock.t < 2.0:
        for loop in loops.values():
            loop.tick(clock.t)
        clock.t = round(clock.t + TICK, 6)
    for i, name in enumerate(scenes):
        assert shown[name] and all(int(v) == i for v in shown[name]), (name, shown[name])
        assert loops[name].shown.passes == 2
