"""Procedural kinds: a noise `terrain` heightfield and a `flutes` modifier (fluted columns).

Both are bounds whose fields are steeper than 1; the catalog derives their Lipschitz
constants analytically from the parameters, and the generated map() multiplies by the
inverse (the step factor). The value noise uses an integer hash that numpy reproduces
bit for bit (uint32 arithmetic), so the numpy twin is an exact oracle.
"""
from __future__ import annotations

import math

import numpy as np

from ..bounds import union_bounds
from ..catalog import MODIFIER, PRIMITIVE, NodeKind, Param, register

# Largest slope of one octave of value noise: the quintic fade's steepest slope (15/8)
# times the largest difference of two lattice values (2). tests/core checks it.
VALUE_NOISE_MAX_SLOPE = 3.75
OCTAVE_ROTATION = np.array([[0.8, -0.6], [0.6, 0.8]])   # between octaves, against lattice artefacts
SEED_STRIDE = 1013


_MASK = np.uint64(0xFFFFFFFF)


def _mul(h: np.ndarray, k: int) -> np.ndarray:
    """uint32 multiplication with wrap-around (products of two 32-bit values fit in uint64)."""
    return (h * np.uint64(k)) & _MASK


def hash2(ix: np.ndarray, iy: np.ndarray, seed: int) -> np.ndarray:
    """The GLSL hash2 of shaders/lib/noise.glsl, on int32 lattice coordinates."""
    x = (np.asarray(ix, dtype=np.int64) & 0xFFFFFFFF).astype(np.uint64)
    y = (np.asarray(iy, dtype=np.int64) & 0xFFFFFFFF).astype(np.uint64)
    s = np.uint64(int(seed) & 0xFFFFFFFF)
    h = _mul(x, 0x8DA6B343) ^ _mul(y, 0xD8163841) ^ _mul(np.full_like(x, s), 0xCB1AB31F)
    h ^= h >> np.uint64(16)
    h = _mul(h, 0x7FEB352D)
    h ^= h >> np.uint64(15)
    h = _mul(h, 0x846CA68B)
    h ^= h >> np.uint64(16)
    return h


def lattice_value(ix, iy, seed) -> np.ndarray:
    return (hash2(ix, iy, seed) >> np.uint64(8)).astype(np.float64) * (2.0 / 16777216.0) - 1.0


def value_noise(x: np.ndarray, y: np.ndarray, seed: int) -> np.ndarray:
    fx, fy = np.floor(x), np.floor(y)
    tx, ty = x - fx, y - fy
    ix, iy = fx.astype(np.int64), fy.astype(np.int64)
    a = lattice_value(ix, iy, seed)
    b = lattice_value(ix + 1, iy, seed)
    c = lattice_value(ix, iy + 1, seed)
    d = lattice_value(ix + 1, iy + 1, seed)
    ux = tx * tx * tx * (tx * (tx * 6.0 - 15.0) + 10.0)
    uy = ty * ty * ty * (ty * (ty * 6.0 - 15.0) + 10.0)
    return (a + (b - a) * ux) + ((c + (d - c) * ux) - (a + (b - a) * ux)) * uy


def terrain_height(x, y, amplitude, frequency, octaves, seed):
    h = np.zeros_like(x, dtype=np.float64)
    px, py = x * frequency, y * frequency
    amp = amplitude
    for i in range(int(octaves)):
        h = h + amp * value_noise(px, py, seed + i * SEED_STRIDE)
        px, py = (OCTAVE_ROTATION[0, 0] * px + OCTAVE_ROTATION[0, 1] * py) * 2.0, \
                 (OCTAVE_ROTATION[1, 0] * px + OCTAVE_ROTATION[1, 1] * py) * 2.0
        amp *= 0.5
    return h


def terrain_max_height(amplitude, octaves) -> float:
    return amplitude * (2.0 - 2.0 ** (1 - int(octaves)))


def sd_terrain(p, amplitude, frequency, octaves, seed):
    hmax = terrain_max_height(amplitude, octaves)
    out = p[:, 2] - hmax
    below = p[:, 2] <= 1.1 * hmax
    if np.any(below):
        q = p[below]
        out = out.copy()
        out[below] = q[:, 2] - terrain_height(q[:, 0], q[:, 1], amplitude, frequency, octaves, seed)
    return out


def terrain_lipschitz(a, _aabb) -> float:
    """|grad (z - h)| <= sqrt(1 + G^2); each octave's slope is A f * VALUE_NOISE_MAX_SLOPE."""
    g = VALUE_NOISE_MAX_SLOPE * a["amplitude"] * a["frequency"] * int(a["octaves"])
    return math.sqrt(1.0 + g * g)


def op_flutes(d, q, count, depth, radius):
    rho = np.sqrt(q[:, 0] ** 2 + q[:, 1] ** 2)
    ang = np.arctan2(q[:, 1], q[:, 0])
    m = depth * np.minimum(1.0, rho / max(radius, 1e-12)) * (0.5 + 0.5 * np.sin(count * ang))
    return d + m


def flutes_lipschitz(a, _aabb) -> float:
    """1 + |grad m|: the groove term's radial slope depth/R and angular slope depth*count/(2R)."""
    r = max(a["radius"], 1e-12)
    return 1.0 + a["depth"] / r * math.sqrt(1.0 + 0.25 * a["count"] ** 2)


register(NodeKind(
    name="terrain", category=PRIMITIVE, label="Noise Terrain", continuous=False,
    description="A heightfield of value-noise octaves over the local XY plane, solid below; unbounded.",
    params=(Param("amplitude", "float", 4.0, 0.0, 1e4, "m", "height of the first octave"),
            Param("frequency", "float", 0.05, 1e-6, 1e3, "1/m", "lattice cells per metre of the first octave"),
            Param("octaves", "int", 4, 1, 12, "", "octaves, each twice the frequency and half the height"),
            Param("seed", "int", 0, 0, 1_000_000, "", "noise seed")),
    glsl="sdTerrain({p}, {amplitude}, {frequency}, {octaves}, {seed})",
    exact=False,
    weakness="vertical distance: steeper than 1 on slopes, so traced with the step factor 1/sqrt(1 + G^2); "
             "well above the highest possible peak it is the distance to that level",
    reference=lambda p, amplitude, frequency, octaves, seed: sd_terrain(p, amplitude, frequency, octaves, seed),
    lipschitz=terrain_lipschitz, aabb=lambda a: None, lib="lib/noise.glsl",
    display=("PLAIN_AXES", lambda a: max(a["amplitude"], 1.0))))

register(NodeKind(
    name="flutes", category=MODIFIER, label="Flutes",
    description="Cuts vertical grooves around the local Z axis into its operands (fluted columns): "
                "the surface moves in by depth * (0.5 + 0.5 sin(count * angle)).",
    params=(Param("count", "int", 16, 1, 1024, "", "grooves around the axis"),
            Param("depth", "float", 0.03, 0.0, 1e3, "m", "groove depth"),
            Param("radius", "float", 0.5, 1e-6, 1e4, "m", "distance from the axis where the grooves reach full depth")),
    glsl="opFlutes({d}, {p}, {count}, {depth}, {radius})",
    exact=False, weakness="a bound: steeper than 1 where the grooves turn, traced with its step factor",
    reference=lambda d, q, count, depth, radius: op_flutes(d, q, count, depth, radius),
    lipschitz=flutes_lipschitz, bound_op=lambda a, boxes: union_bounds(boxes),
    min_children=1, max_children=None, has_space=True, display=("SINGLE_ARROW", lambda a: 1.0)))
