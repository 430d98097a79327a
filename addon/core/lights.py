"""Lights packed for the GPU: one block of LIGHT_TEXELS texels per light, after the nodes.

Radiometry follows Blender's conventions: a sun's energy is irradiance (W/m^2); point
and spot lights emit `energy` watts uniformly (intensity energy / 4 pi per steradian); an
area light emits `energy` watts from one side with a cosine falloff (intensity
energy / pi * cos). Softness: a sun's angle is its angular diameter; point and spot
lights have a radius (Blender's soft size); an area light's radius is half its size.
"""
from __future__ import annotations

import math

import numpy as np

from .constants import LightType
from .flatten import LIGHT_TEXELS
from .scene import Scene

def light_radius(li) -> float:
    if li.type in ("POINT", "SPOT"):
        return li.radius
    if li.type == "AREA":
        return 0.5 * (li.size if li.shape in ("SQUARE", "DISK") else 0.5 * (li.size + li.size_y))
    return 0.0


def pack_lights(scene: Scene) -> np.ndarray:
    out = np.zeros((LIGHT_TEXELS * len(scene.lights), 4), dtype=np.float32)
    for i, li in enumerate(scene.lights):
        m = li.matrix()
        pos = m[:3, 3]
        direction = li.direction()
        b = i * LIGHT_TEXELS
        out[b + 0] = (*pos, LightType[li.type])
        out[b + 1] = (*direction, light_radius(li))
        out[b + 2] = (*(np.asarray(li.color) * li.energy), 1.0 if li.cast_shadows else 0.0)
        out[b + 3] = (math.cos(0.5 * li.spot_size), li.spot_blend, math.tan(0.5 * li.angle), 0.0)
    return out
