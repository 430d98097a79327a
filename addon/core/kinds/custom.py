"""The custom GLSL kind (issue 26, item 3): an expert's `float sdf(vec3 p, ...)` from a .glsl file or
a Blender text block (core/customglsl.py), with its named values in the node's value slots, the
Lipschitz bound its author states (the step factor is its inverse) and the box its solid lies in
(for bounds and culling; zero: unbounded)."""
from __future__ import annotations

import numpy as np

from pathlib import Path

from .. import customglsl
from ..catalog import PRIMITIVE, NodeKind, Param, register

# the default: a ball of gyroid lattice, 1-Lipschitz (presets/assets/gyroid_ball.glsl)
EXAMPLE = Path(__file__).resolve().parents[3] / "presets" / "assets" / "gyroid_ball.glsl"
VALUE_LIMIT = 1e6                 # a value slot's range, either way
SLOTS = tuple(Param(s, "float", 0.0, -VALUE_LIMIT, VALUE_LIMIT, description="a float value of the function "
                    "(named by it)") for s in customglsl.FLOAT_SLOTS) + \
    tuple(Param(s, "vec3", (0.0, 0.0, 0.0), -VALUE_LIMIT, VALUE_LIMIT, description="a vec3 value of the function "
                "(named by it)") for s in customglsl.VECTOR_SLOTS)
GLSL = "sdCustom({custom_id}, {p}, " + ", ".join("{%s}" % s for s in customglsl.FLOAT_SLOTS +
                                                   customglsl.VECTOR_SLOTS) + ")"


def _box(a):
    e = np.asarray(a["extent"], dtype=np.float64)
    return None if not (e > 0).any() else (-e, e)


def _reference(p, **a):
    """No numpy twin runs the code: the distance to its box (a bound outside it), or far where it is
    unbounded. It serves the camera-inside test of the paper's inflation and the bounds."""
    box = _box(a)
    if box is None:
        return np.full(len(p), 1e30)
    q = np.abs(np.asarray(p, dtype=np.float64)) - box[1]
    return np.linalg.norm(np.maximum(q, 0.0), axis=1)


register(NodeKind(
    name="glsl", category=PRIMITIVE, label="Custom GLSL",
    description="Your own distance function: 'float sdf(vec3 p, ...)' in a .glsl file or a Blender text "
                "block, its float and vec3 parameters shown as the node's values; its Lipschitz bound keeps "
                "stepping safe.",
    params=(Param("file", "str", str(EXAMPLE), unit="path", description="the .glsl file (or the text block's code)"),
            Param("lipschitz", "float", 1.0, 1e-3, 1e4, "", "the function's steepest slope: 1 for a true "
                  "distance, more for a bound that grows faster", packed=False),
            Param("extent", "vec3", (1.0, 1.0, 1.0), 0.0, 1e6, "m", "the half size of the box the solid lies "
                  "in, around the node (0: unbounded)", packed=False)) + SLOTS,
    glsl=GLSL, exact=False, lib=customglsl.LIB,
    weakness="the author's code: a bound only as good as the Lipschitz value given, and no numpy twin (the "
             "reference is its box's distance)",
    reference=_reference, aabb=_box,
    lipschitz=lambda a, _aabb=None: float(a["lipschitz"]),
    display=("CUBE", lambda a: float(max(np.max(a["extent"]), 0.5))),
    custom=lambda a: customglsl.function_of(a["file"]),
    derived=(Param("custom_id", "float", 0.0, description="the function's index among the scene's"),),
    continuous=False))
