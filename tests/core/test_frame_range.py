"""Frame ranges and Blender's #### naming (core/frame_range.py)."""
from pathlib import Path

import pytest

from addon.core.frame_range import FrameRangeError, format_frames, frame_path, has_frame_chars, parse_frames


@pytest.mark.parametrize("text, frames", [
    ("1-6", (1, 2, 3, 4, 5, 6)),
    ("1-10:3", (1, 4, 7, 10)),
    ("7", (7,)),
    ("-2-1", (-2, -1, 0, 1)),
    ("1-3,10,20-24:2", (1, 2, 3, 10, 20, 22, 24)),
    ("5-6,1-2", (5, 6, 1, 2)),              # in the order written
    ("1-4,3-5", (1, 2, 3, 4, 5)),           # each frame once
    (" 1 - 3 : 2 ", (1, 3)),
])
def test_ranges(text, frames):
    assert parse_frames(text) == frames


@pytest.mark.parametrize("text, fragment", [
    ("", "empty frame range"),
    ("6-1", "ends before it starts"),
    ("1-6:0", "step 0"),
    ("a-b", "is not a frame range"),
    ("1-6:2:3", "is not a frame range"),
    ("1..6", "is not a frame range"),
    ("1,,2", "is not a frame range"),
    ("1-2000000", "outside Blender's"),
])
def test_bad_ranges_say_what_and_how(text, fragment):
    with pytest.raises(FrameRangeError, match=fragment) as e:
        parse_frames(text)
    assert "\n" not in str(e.value) and "--frames" in str(e.value)


@pytest.mark.parametrize("frames", [(1, 2, 3), (1, 3, 5, 7), (4,), (1, 2, 10, 20, 30, 31), (5, 1), (2, 4)])
def test_format_frames_is_read_back_the_same(frames):
    assert parse_frames(format_frames(frames)) == frames


def test_format_frames_is_short():
    assert format_frames(range(1, 251)) == "1-250"
    assert format_frames(range(1, 251, 10)) == "1-241:10"
    assert format_frames([3]) == "3"


@pytest.mark.parametrize("pattern, frame, name", [
    ("out/frame_####.exr", 7, "frame_0007.exr"),
    ("out/frame_####.exr", 12345, "frame_12345.exr"),     # wider than the run, as Blender writes it
    ("out/frame_####.exr", -7, "frame_-0007.exr"),       # Blender 5.0.1's render.frame_path(frame=-7)
    ("out/f_##.png", -123, "f_-123.png"),
    ("out/f_#.png", 3, "f_3.png"),
    ("out/a##_b###.exr", 5, "a##_b005.exr"),              # the last run is the frame
])
def test_frame_path_is_blenders_naming(pattern, frame, name):
    p = frame_path(pattern, frame)
    assert p.name == name and p.parent == Path(pattern).parent


def test_a_pattern_without_hashes_is_refused_with_an_example():
    assert not has_frame_chars("out#/frame.exr")           # a # in a folder is not a frame number
    with pytest.raises(FrameRangeError, match=r"frame_####\.exr"):
        frame_path("out/frame.exr", 1)
