"""Values that Python and the shaders share, each defined once here: the shaders receive them as
the #defines of glsl_defines(), which addon/gpu/shaders.py puts at the top of every source, so
no number is written in two languages."""
from __future__ import annotations

import math
from enum import IntEnum, StrEnum

FAR = 1e30              # farther than anything: an empty union's distance, an unbounded half extent, "no skip"
NO_HIT_DEPTH = 1e10     # the depth (EXR Z, Frame.depth) where nothing was hit
# A cone that holds every ray through a texel of f pixels reaches its corners: half a diagonal,
# f * PIXEL_HALF_DIAGONAL pixel widths, times CONE_MARGIN to spare (the skipping pre-pass's cone,
# addon/gpu/methods.py, and the inverted pyramid's, shaders/passes/ipr_level.frag)
PIXEL_HALF_DIAGONAL = math.sqrt(0.5)
CONE_MARGIN = 1.01
# llvmpipe ends a shader invocation after this many loop iterations in all, counted over every loop it
# runs (python -m addon micro shows it); the tracing loops stop at ITER_BUDGET, counted by ITERS() in
# the shaders, and the frame says how many samples they cut short, instead of letting the driver stop
# them mid-way and leave garbage
DRIVER_LOOP_CAP = 65535
ITER_BUDGET = 60000
# An instanced program's primary rays read their tile's lists (every member whose bound meets the tile's
# frustum, at every step) until the invocation has run this many iterations, and then the cells' lists
# (the members that can be nearest around the point, sorted by a bound so that the walk stops early):
# a ray that crawls along a surface seen edge-on past a long list (the stress case sunk_spheres: about
# 160 members at each of thousands of steps) costs the few members near it, not its tile's
RAY_CELLS_AFTER = 4096
MAX_PREPASS_SHADOW_LIGHTS = 6   # lights whose shadows the skipping pre-pass traces: an RGBA target each (with the
                                # head start and the counts, 8); later lights trace in full


class LightType(IntEnum):
    """A light's type as packed for the GPU (addon/core/lights.py; shaders/lib/lights.glsl)."""
    SUN = 0
    POINT = 1
    SPOT = 2
    AREA = 3


class HeadStartMode(IntEnum):
    """How the skipping pre-pass finds its head starts (TraceSettings.head_start; the HEAD_START_MODE
    define of shaders/passes/prepass.frag): the paper's inflated fields, or the conservative cone."""
    PAPER = 0
    CONSERVATIVE = 1


class MapVariant(IntEnum):
    """The generated map functions of a program (core/codegen.py, core/instanced.py): the distance, the
    distance with the material, the pre-pass's inflated distance; a probe picks one by its value
    (the uVariant uniform of shaders/passes/probe.frag, tested against the SDF_VARIANT_* defines)."""
    MAP = 0
    MAP_MAT = 1
    MAP_PRE = 2

    @property
    def function(self) -> str:
        """The GLSL function's name (map, mapMat, mapPre), the name passes and probes ask for."""
        head, *rest = self.name.lower().split("_")
        return head + "".join(word.title() for word in rest)

    @classmethod
    def of(cls, function: str) -> "MapVariant":
        for v in cls:
            if v.function == function:
                return v
        raise ValueError(f"no map function {function!r} (one of {', '.join(v.function for v in cls)})")


class ListMode(StrEnum):
    """Where an instanced program's ranges take their members from (core/instanced.py; the letter ends
    the names of the shape functions generated for the mode): all of them, the tile's lists, the
    cells' lists, or a primary ray's tile's lists until RAY_CELLS_AFTER and the cells' after. The
    lists' GLSL (shaders/lib/instanced.glsl) is compiled in by the LISTS_TILES and LISTS_CELLS
    defines that list_defines() gives for the modes a pass traces with."""
    ALL = "G"
    TILE = "T"
    CELL = "C"
    TILE_THEN_CELL = "B"

    @property
    def reads_tiles(self) -> bool:
        return self in (ListMode.TILE, ListMode.TILE_THEN_CELL)

    @property
    def reads_cells(self) -> bool:
        return self in (ListMode.CELL, ListMode.TILE_THEN_CELL)


def list_defines(*modes: ListMode) -> dict[str, int]:
    """The defines that compile in the lists' GLSL that the modes read (shaders/lib/instanced.glsl)."""
    modes = tuple(ListMode(m) for m in modes)
    return {"LISTS_TILES": int(any(m.reads_tiles for m in modes)),
            "LISTS_CELLS": int(any(m.reads_cells for m in modes))}


class TraceStatus(IntEnum):
    """How a primary trace ended (the Trace struct of shaders/lib/common.glsl); frames report the
    STEP_LIMIT samples per pixel (Frame.step_limit)."""
    MISS = 0
    HIT = 1
    STEP_LIMIT = 2


def glsl_literal(value) -> str:
    """A Python number as GLSL source: ints (enums, bools) as ints, floats with a point or an exponent
    (repr's shortest round trip, which the compiler rounds to the float32 the old literals gave)."""
    if isinstance(value, (bool, int)):
        return str(int(value))
    if not math.isfinite(value):
        raise ValueError(f"{value!r} has no GLSL literal")
    text = repr(float(value))
    return text if ("." in text or "e" in text) else text + ".0"


def glsl_defines() -> dict[str, str]:
    """The shared values as GLSL #defines (name -> literal), prefixed SDF_ so that no shader's own
    names can clash with them."""
    out = {"SDF_FAR": FAR, "SDF_NO_HIT_DEPTH": NO_HIT_DEPTH, "SDF_PI": math.pi,
           "SDF_PIXEL_HALF_DIAGONAL": PIXEL_HALF_DIAGONAL, "SDF_CONE_MARGIN": CONE_MARGIN,
           "SDF_MAX_PREPASS_SHADOW_LIGHTS": MAX_PREPASS_SHADOW_LIGHTS, "SDF_ITER_BUDGET": ITER_BUDGET}
    out.update({f"SDF_LIGHT_{t.name}": t for t in LightType})
    out.update({f"SDF_TRACE_{s.name}": s for s in TraceStatus})
    out.update({f"SDF_HEAD_START_{m.name}": m for m in HeadStartMode})
    out.update({f"SDF_VARIANT_{v.name}": v for v in MapVariant})
    return {k: glsl_literal(v) for k, v in out.items()}
