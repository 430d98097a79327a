"""Frame ranges and Blender's `####` file naming.

A range is written as Open Job Description and Blender's command line write them: `START-END`,
`START-END:STEP`, a single frame `N`, or several of these separated by commas (`1-10,20,30-40:5`).
Frames are rendered in the order written; a frame named twice is rendered once.

A file pattern names the frame with a run of `#` in its file name (`frame_####.exr`): the last run
is replaced by the frame number, its digits zero-padded to the run's length (`frame_0007.exr`,
`frame_-0007.exr` for frame -7), as Blender's `BLI_path_frame` does (`%.*d`: the sign is not counted).
"""
from __future__ import annotations

import re
from pathlib import Path

from .errors import SDFError

MAX_FRAMES = 1_000_000
FRAME_LIMIT = 1_048_574          # Blender's MAXFRAME


class FrameRangeError(SDFError):
    pass


_ITEM = re.compile(r"^\s*(-?\d+)\s*(?:-\s*(-?\d+)\s*(?::\s*(-?\d+)\s*)?)?$")


def parse_frames(text: str, where: str = "--frames") -> tuple[int, ...]:
    """The frames a range names, in order, each once."""
    if not isinstance(text, str) or not text.strip():
        raise FrameRangeError(f"{where}: empty frame range; write START-END[:STEP], e.g. 1-250 or 1-250:10")
    frames: list[int] = []
    seen: set[int] = set()
    for item in text.split(","):
        m = _ITEM.match(item)
        if m is None:
            raise FrameRangeError(f"{where}: '{item.strip()}' in '{text}' is not a frame range; write "
                                  f"START-END[:STEP] or a frame number, e.g. 1-250:10 or 1-6,10")
        longest = max((g.lstrip("-") for g in m.groups() if g is not None), key=len)
        if len(longest) > 12:                # int() refuses more than 4,300 digits; no frame has 13
            raise FrameRangeError(f"{where}: {longest[:12]}... in '{item.strip()[:40]}' has {len(longest)} digits; "
                                  f"frames are -{FRAME_LIMIT} .. {FRAME_LIMIT}")
        start = int(m.group(1))
        end = int(m.group(2)) if m.group(2) is not None else start
        step = int(m.group(3)) if m.group(3) is not None else 1
        if step < 1:
            raise FrameRangeError(f"{where}: step {step} in '{item.strip()}' must be 1 or more")
        if end < start:
            raise FrameRangeError(f"{where}: '{item.strip()}' ends before it starts; write the smaller frame first")
        for f in (start, end):
            if abs(f) > FRAME_LIMIT:
                raise FrameRangeError(f"{where}: frame {f} is outside Blender's -{FRAME_LIMIT} .. {FRAME_LIMIT}")
        if (end - start) // step + 1 + len(frames) > MAX_FRAMES:
            raise FrameRangeError(f"{where}: '{text}' names more than {MAX_FRAMES} frames")
        for f in range(start, end + 1, step):
            if f not in seen:
                seen.add(f)
                frames.append(f)
    return tuple(frames)


def format_frames(frames) -> str:
    """The shortest range text of these frames (in their order), as parse_frames reads it."""
    frames = list(frames)
    parts: list[str] = []
    i = 0
    while i < len(frames):
        j = i + 1
        step = frames[j] - frames[i] if j < len(frames) else 1
        if step >= 1:
            while j + 1 < len(frames) and frames[j + 1] - frames[j] == step:
                j += 1
        if j < len(frames) and step >= 1 and (j - i >= 2 or step == 1):
            parts.append(f"{frames[i]}-{frames[j]}" + (f":{step}" if step != 1 else ""))
            i = j + 1
        else:
            parts.append(str(frames[i]))
            i += 1
    return ",".join(parts)


_RUN = re.compile(r"#+")


def has_frame_chars(pattern) -> bool:
    return bool(_RUN.search(Path(pattern).name))


def frame_path(pattern, frame: int) -> Path:
    """The pattern with the last run of `#` in its file name replaced by the frame number."""
    p = Path(pattern)
    runs = list(_RUN.finditer(p.name))
    if not runs:
        raise FrameRangeError(f"{p}: the file name has no #### for the frame number; write e.g. "
                              f"{p.with_name(p.stem + '_####' + p.suffix)}")
    m = runs[-1]
    n = m.end() - m.start()
    number = ("-" if frame < 0 else "") + f"{abs(frame):0{n}d}"
    return p.with_name(p.name[:m.start()] + number + p.name[m.end():])
