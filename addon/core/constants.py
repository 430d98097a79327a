"""Values that Python and the shaders share, each defined once here (the shaders receive them as
#defines from addon/gpu/shaders.py, so no number is written in two languages)."""
from __future__ import annotations

FAR = 1e30              # farther than anything: an empty union's distance, an unbounded half extent, "no skip"
NO_HIT_DEPTH = 1e10     # the depth (EXR Z, Frame.depth) where nothing was hit
