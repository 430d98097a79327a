"""Operator node kinds: combinations, domain operators and distance modifiers.

Combination kinds fold their operands pairwise, left to right (subtraction: the first
operand minus all the others). Domain and modifier kinds union their operands first.
"""
from __future__ import annotations

import math

import numpy as np

from ..bounds import expand, intersect_bounds, union_bounds
from ..catalog import COMBINE, CUTTERS, DOMAIN, MEMBERS, MODIFIER, NodeKind, Param, register
from ..constants import FAR

# ---- numpy twins -------------------------------------------------------------


def op_smooth_union(a, b, k):
    k = max(k, 1e-12)
    h = np.maximum(k - np.abs(a - b), 0.0) / k
    return np.minimum(a, b) - h * h * k * 0.25


def op_smooth_subtraction(a, b, k):
    return -op_smooth_union(-a, b, k)


def op_smooth_intersection(a, b, k):
    return -op_smooth_union(-a, -b, k)


def op_repeat_cell(p, spacing, count, offset=None):
    """Numpy twin of opRepeatCell (shaders/lib/repeat.glsl): the point in the frame of the cell
    `offset` cells away from the nearest one (limited repetition: clamped to the cells that exist);
    without an offset, the nearest cell's."""
    s = np.asarray(spacing, dtype=np.float64)
    n = np.asarray(count, dtype=np.float64)
    on = (s > 1e-30).astype(np.float64)
    ss = np.where(on > 0, s, 1.0)
    h = 0.5 * (n - 1.0)
    id_endless = np.round(p / ss)
    id_limited = np.round(p / ss + h)
    if offset is not None:      # nothing added without one: -0.0 + 0.0 would be +0.0
        off = np.asarray(offset, dtype=np.float64)
        id_endless, id_limited = id_endless + off, id_limited + off
    id_limited = np.clip(id_limited, 0.0, np.maximum(n - 1.0, 0.0)) - h
    ids = np.where(n >= 0.5, id_limited, id_endless)
    return p - ss * ids * on


def op_mirror(p, axes):
    ax = np.asarray(axes, dtype=bool)
    return np.where(ax, np.abs(p), p)


def op_polar_repeat(p, count):
    n = max(float(count), 1.0)
    sector = 2.0 * math.pi / n
    a = np.arctan2(p[:, 1], p[:, 0]) + 0.5 * sector
    a = a - sector * np.floor(a / sector) - 0.5 * sector
    r = np.sqrt(p[:, 0] ** 2 + p[:, 1] ** 2)
    return np.stack([r * np.cos(a), r * np.sin(a), p[:, 2]], axis=-1)


def op_elongate(p, size):
    e = 0.5 * np.asarray(size, dtype=np.float64)
    return p - np.clip(p, -e, e)


def op_twist(p, rate):
    a = rate * p[:, 2]
    c, s = np.cos(a), np.sin(a)
    return np.stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1], p[:, 2]], axis=-1)


def op_warp_bound(d, p, bound):
    """Numpy twin of opWarpBound: the warped field inside the cylinder, the distance to it outside."""
    r, lo, hi, margin = bound
    if r >= FAR:
        return d
    rho = np.sqrt(p[:, 0] ** 2 + p[:, 1] ** 2)
    c, hh = 0.5 * (lo + hi), 0.5 * (hi - lo)
    dx = rho - r
    dz = np.abs(p[:, 2] - c) - hh
    outside = np.minimum(np.maximum(dx, dz), 0.0) + np.sqrt(np.maximum(dx, 0.0) ** 2 + np.maximum(dz, 0.0) ** 2)
    return np.where(outside > 0.0, outside + margin, np.maximum(d, outside))


def op_bend(p, rate):
    a = rate * p[:, 0]
    c, s = np.cos(a), np.sin(a)
    return np.stack([c * p[:, 0] + s * p[:, 2], p[:, 1], -s * p[:, 0] + c * p[:, 2]], axis=-1)


def _twist_lipschitz(rate: float, rho: float) -> float:
    """Largest singular value of a twist's Jacobian, I + u e_z^T with u (length rate * rho) normal to e_z."""
    c = abs(rate) * rho
    return 0.5 * (c + math.sqrt(c * c + 4.0))


def _bend_lipschitz(rate: float, rho: float) -> float:
    """A bend's Jacobian is a rotation times I + u e_x^T with |u| = rate * rho in any direction: 1 + |u|."""
    return 1.0 + abs(rate) * rho


def warp_tightness(inverse_contraction: float) -> float:
    """A warp's field over the distance to its bound: inside its cylinder the operand's field at the
    warped point, at least the distance times 1 / the inverse warp's slope; outside, the distance to
    the cylinder plus its margin, which near the cylinder's rim is as little as 1 / sqrt(2) of the
    distance to the bound's box (the margin counts once, the box's corner twice). Both at once."""
    return inverse_contraction / math.sqrt(2.0)


def _bend_inverse_contraction(rate: float, rho: float) -> float:
    """1 / the steepest slope of the inverse bend: (I + u e_x^T)^-1 = I - u e_x^T / (1 + u_x) with
    |u| = rate * rho, so its norm is at most 1 + |u| / (1 - |u|), i.e. 1 / (1 - |u|) (a bend that
    folds its operands over, |u| >= 1, keeps a token 1e-3)."""
    return max(1.0 - abs(rate) * rho, 1e-3)


def warp_cylinder(aabb, radial_axes, axis) -> tuple[float, float, float, float]:
    """The cylinder (radius, lo, hi, margin) around `axis` holding the box, grown by a margin."""
    if aabb is None:            # operands unbounded (a plane): no region to clamp to
        return (FAR, -FAR, FAR, 0.0)
    lo, hi = aabb
    r = math.sqrt(sum(max(abs(float(lo[i])), abs(float(hi[i]))) ** 2 for i in radial_axes))
    margin = 0.1 * r + 1e-3
    return (r + margin, float(lo[axis]) - margin, float(hi[axis]) + margin, margin)


# How much steeper than on its operands' bound a warp may make the field to clamp further out: a
# warp of negligible rate then clamps nowhere near its operands (its field is theirs) for a step
# factor 1 % smaller, and a strong one clamps where it did.
WARP_SLOPE_ALLOWANCE = 0.01


def _widened(cyl, extra):
    """The cylinder grown by `extra` radially and along its axis, and its margin with it: the
    operands still lie that far inside it (unbounded beyond 1e6 m)."""
    r, lo, hi, margin = cyl
    if r >= FAR or extra >= 1e6:
        return (FAR, -FAR, FAR, 0.0)
    return (r + extra, lo - extra, hi + extra, margin + extra)


def _twist_cylinder(a, aabb):
    # the twist's slope grows by rate / 2 per metre of radius (for small rates)
    rate = abs(a["rate"])
    extra = 2.0 * WARP_SLOPE_ALLOWANCE / rate if rate > 0 else FAR
    return _widened(warp_cylinder(aabb, (0, 1), 2), extra)


def _bend_cylinder(a, aabb):
    # the bend's slope grows by rate per metre of radius
    rate = abs(a["rate"])
    extra = WARP_SLOPE_ALLOWANCE / rate if rate > 0 else FAR
    return _widened(warp_cylinder(aabb, (0, 2), 1), extra)


MAX_REPEAT_REACH = 3      # cells per axis and side; content wider than that is a modelling error


def repeat_reach(a: dict, inner) -> tuple[tuple[int, int, int], float]:
    """How many neighbouring cells per axis an operand that crosses its cell reaches, and a
    lower bound on the distance to the operands of every cell beyond that reach."""
    if inner is None:
        return (0, 0, 0), FAR
    s = np.asarray(a["spacing"], dtype=np.float64)
    n = np.asarray(a["count"], dtype=np.float64)
    extent = np.maximum(np.abs(inner[0]), np.abs(inner[1]))
    reach, bound = [], FAR
    for i in range(3):
        if s[i] <= 1e-30 or (n[i] >= 0.5 and n[i] <= 1.5):
            reach.append(0)
            continue
        if extent[i] <= 0.5 * s[i]:
            reach.append(0)                  # the operands fit their cell: exact as it is
            continue
        # cells out to k away; the ones beyond lie at least (k + 1/2) s - extent away, kept
        # at a quarter cell or more so that the bound never fakes a surface
        k = math.floor(extent[i] / s[i] + 0.5)
        if (k + 0.5) * s[i] - extent[i] < 0.25 * s[i]:
            k += 1
        k = min(MAX_REPEAT_REACH, k)
        reach.append(k)
        bound = min(bound, max((k + 0.5) * s[i] - extent[i], 0.0))
    return tuple(reach), float(bound)


# ---- bounds of operator results (numpy (lo, hi) pairs, None = unbounded) ----------

def _bound_union(a, boxes):
    return expand(union_bounds(boxes), a.get("k", 0.0))


def _bound_subtraction(a, boxes):
    return expand(boxes[0], a.get("k", 0.0))


def _bound_intersection(a, boxes):
    return intersect_bounds(boxes)


def _radial(box):
    lo, hi = box
    return float(np.sqrt(np.maximum(lo[:2] ** 2, hi[:2] ** 2).sum()))


def _bound_repeat(a, boxes):
    inner = union_bounds(boxes)
    if inner is None:
        return None
    s = np.asarray(a["spacing"], dtype=np.float64)
    n = np.asarray(a["count"], dtype=np.float64)
    on = s > 1e-30
    if np.any(on & (n < 0.5)):
        return None                      # endless along some axis
    reach = np.where(on, 0.5 * (np.maximum(n, 1.0) - 1.0) * s, 0.0)
    return inner[0] - reach, inner[1] + reach


def _bound_mirror(a, boxes):
    inner = union_bounds(boxes)
    if inner is None:
        return None
    ax = np.asarray(a["axes"], dtype=bool)
    m = np.maximum(np.abs(inner[0]), np.abs(inner[1]))
    return np.where(ax, -m, inner[0]), np.where(ax, m, inner[1])


def _bound_around_z(a, boxes):
    inner = union_bounds(boxes)
    if inner is None:
        return None
    r = _radial(inner)
    return np.array([-r, -r, inner[0][2]]), np.array([r, r, inner[1][2]])


def _bound_elongate(a, boxes):
    return expand(union_bounds(boxes), 0.5 * np.asarray(a["size"], dtype=np.float64))


def _bound_ball(a, boxes):
    inner = union_bounds(boxes)
    if inner is None:
        return None
    r = float(np.linalg.norm(np.maximum(np.abs(inner[0]), np.abs(inner[1]))))
    return np.full(3, -r), np.full(3, r)


# ---- combination operators ------------------------------------------------------

def _combine(name, label, description, glsl, glsl_m, reference, bound_op, params=(), exact=True, weakness="",
             bound_grow=None, tightness=None, operands="", plain_union=False):
    return register(NodeKind(
        name=name, category=COMBINE, label=label, description=description, params=tuple(params),
        glsl=glsl, glsl_material=glsl_m, exact=exact, weakness=weakness, reference=reference,
        bound_op=bound_op, bound_grow=bound_grow, tightness=tightness, operands=operands, plain_union=plain_union,
        min_children=1, max_children=None, has_space=False, display=("PLAIN_AXES", lambda p: 0.5)))


_K = Param("k", "float", 0.25, 0.0, 1e3, "m", "how far apart the operands blend into each other",
           label="Blend Radius")

_combine("union", "Union", "Everything in any operand.",
         "opUnion({a}, {b})", "opUnionM({a}, {b})", lambda a, b: np.minimum(a, b), _bound_union,
         exact=False, weakness="exact outside the shapes, a bound inside where they overlap", operands=MEMBERS,
         plain_union=True)
_combine("subtraction", "Subtraction", "The first operand minus all the others.",
         "opSubtraction({a}, {b})", "opSubtractionM({a}, {b})", lambda a, b: np.maximum(a, -b), _bound_subtraction,
         exact=False, weakness="a bound: underestimates near the cut", operands=CUTTERS)
def _intersection_tightness(a, _aabb=None) -> float:
    """max(a, b) is at least the larger distance to the operands' boxes, and per axis the distance to
    the overlap of two axis-aligned boxes is the larger of the two: at most sqrt(2) times that."""
    return 1.0 / math.sqrt(2.0)


_combine("intersection", "Intersection", "What all operands share.",
         "opIntersection({a}, {b})", "opIntersectionM({a}, {b})", lambda a, b: np.maximum(a, b), _bound_intersection,
         exact=False, weakness="a bound: underestimates outside near edges", tightness=_intersection_tightness)
_combine("smooth_union", "Smooth Union", "A union blended over a radius k.",
         "opSmoothUnion({a}, {b}, {k})", "opSmoothUnionM({a}, {b}, {k})",
         lambda a, b, k: op_smooth_union(a, b, k), _bound_union, params=(_K,),
         exact=False, weakness="a bound inside the blend region", bound_grow=lambda a: a["k"],
         operands=MEMBERS)
_combine("smooth_subtraction", "Smooth Subtraction", "A subtraction blended over a radius k.",
         "opSmoothSubtraction({a}, {b}, {k})", "opSmoothSubtractionM({a}, {b}, {k})",
         lambda a, b, k: op_smooth_subtraction(a, b, k), _bound_subtraction, params=(_K,),
         exact=False, weakness="a bound inside the blend region", bound_grow=lambda a: a["k"],
         operands=CUTTERS)
_combine("smooth_intersection", "Smooth Intersection", "An intersection blended over a radius k.",
         "opSmoothIntersection({a}, {b}, {k})", "opSmoothIntersectionM({a}, {b}, {k})",
         lambda a, b, k: op_smooth_intersection(a, b, k), _bound_intersection, params=(_K,),
         exact=False, weakness="a bound inside the blend region", tightness=_intersection_tightness)


# ---- domain operators -------------------------------------------------------------

def _translations(offsets) -> list:
    out = []
    for o in offsets:
        m = np.eye(4)
        m[:3, 3] = o
        out.append(m)
    return out


def _repeat_copies(a, limit):
    s = np.asarray(a["spacing"], dtype=np.float64)
    n = np.asarray(a["count"], dtype=np.int64)
    axes = []
    for i in range(3):
        if s[i] <= 1e-30:
            axes.append([0.0])
        elif n[i] == 0:
            return None                                  # endless
        else:
            axes.append(list(s[i] * (np.arange(n[i]) - 0.5 * (n[i] - 1))))
    if len(axes[0]) * len(axes[1]) * len(axes[2]) > limit:
        return []
    return _translations([(x, y, z) for x in axes[0] for y in axes[1] for z in axes[2]])


def _mirror_copies(a, limit):
    on = [i for i in range(3) if a["axes"][i]]
    out = []
    for mask in range(1 << len(on)):
        m = np.eye(4)
        for j, i in enumerate(on):
            if mask >> j & 1:
                m[i, i] = -1.0
        out.append(m)
    return out


def _polar_copies(a, limit):
    n = max(int(a["count"]), 1)
    if n > limit:
        return []
    out = []
    for k in range(n):
        c, s = math.cos(2 * math.pi * k / n), math.sin(2 * math.pi * k / n)
        m = np.eye(4)
        m[:2, :2] = ((c, -s), (s, c))
        out.append(m)
    return out


def _domain(name, label, description, params, glsl, reference, bound_op, exact=True, weakness="",
            lipschitz=None, warp=None, warp_axes=(0, 1, 2), display=("PLAIN_AXES", lambda p: 0.5), tightness=None,
            copies=None, cell_reach=None, lib="lib/sdf.glsl", max_slope=None):
    # the derived data after the parameters: a warp's cylinder; a repetition's cell bound and reach,
    # then the bound of the cells beyond (codegen's _emit_repeat_reach reads them)
    extra = 1 if warp is not None else (1 + 2 if cell_reach is not None else 0)
    return register(NodeKind(
        name=name, category=DOMAIN, label=label, description=description, params=tuple(params),
        glsl=glsl, exact=exact, weakness=weakness, reference=reference, lipschitz=lipschitz,
        bound_op=bound_op, warp=warp, warp_axes=warp_axes, tightness=tightness, copies=copies,
        operands=MEMBERS if copies is not None else "", cell_reach=cell_reach, extra_texels=extra, lib=lib,
        min_children=1, max_children=None, has_space=True, display=display, continuous=warp is None,
        max_slope=max_slope))


_domain("repeat", "Repeat", "Copies of the operands on a grid; count 0 on an axis repeats endlessly.",
        [Param("spacing", "vec3", (2.0, 2.0, 0.0), 0.0, 1e4, "m", "cell size per axis; 0 means no repetition"),
         Param("count", "ivec3", (0, 0, 0), 0, 1_000_000, "", "cells per axis; 0 means endless")],
        "opRepeatCell({p}, {spacing}, {count}, vec3(0.0))",
        lambda p, spacing, count: op_repeat_cell(p, spacing, count), _bound_repeat, copies=_repeat_copies,
        cell_reach=repeat_reach, lib="lib/repeat.glsl",
        exact=False, weakness="exact for operands mirror-symmetric inside their cell; operands that cross "
                               "it are seen through up to 3 neighbouring cells per axis (a change of structure) "
                               "with a bound on the cells beyond; asymmetric operands that fit can be "
                               "overestimated near the cell walls",
        display=("ARROWS", lambda a: 0.5 * max(max(a["spacing"]), 0.5)))

_domain("mirror", "Mirror", "Mirrors the operands across the local planes x=0, y=0, z=0 that are on.",
        [Param("axes", "bvec3", (True, False, False), None, None, "", "mirror across x=0, y=0, z=0")],
        "opMirror({p}, {axes})",
        lambda p, axes: op_mirror(p, axes), _bound_mirror, copies=_mirror_copies,
        exact=False, weakness="exact for operands on the positive side of each plane",
        display=("ARROWS", lambda a: 0.5))

_domain("polar_repeat", "Polar Repeat", "Copies of the operands around the local Z axis; place them along +X.",
        [Param("count", "int", 6, 1, 4096, "", "copies around the axis")],
        "opPolarRepeat({p}, {count})",
        lambda p, count: op_polar_repeat(p, count), _bound_around_z, copies=_polar_copies,
        exact=False, weakness="exact only while the operands stay inside their sector",
        display=("CIRCLE", lambda a: 0.5))

_domain("elongate", "Elongate", "Stretches the operands by inserting straight sections of the given lengths.",
        [Param("size", "vec3", (0.5, 0.0, 0.0), 0.0, 1e4, "m", "inserted length per axis")],
        "opElongate({p}, {size})",
        lambda p, size: op_elongate(p, size), _bound_elongate,
        exact=True, display=("ARROWS", lambda a: 0.5))

# the steepest warp slope that renders alike (docs/warp_rates.md)
WARP_MAX_SLOPE = {"twist": 7.5, "bend": 15.5}


def _warp(name, label, description, rate, glsl, reference, bound_op, axis, cylinder, warp_axes, lipschitz,
          inverse_contraction, max_slope):
    """A warp (twist, bend): its step factor and tightness from its slope at the radius of the
    cylinder its operands fill, (rate, radius) -> the warp's Lipschitz constant and 1 / the inverse
    warp's; outside that cylinder its field is the distance to it (opWarpBound)."""
    def radius(a, aabb):
        return cylinder(a, aabb)[0]
    return _domain(name, label, description, [rate], glsl, reference, bound_op, max_slope=max_slope,
                   exact=False, weakness=f"steeper than 1 away from the {axis}: step factor from the operands' "
                                         "bound, outside which the field is the distance to that bound",
                   lipschitz=lambda a, aabb: lipschitz(a["rate"], radius(a, aabb)),
                   tightness=lambda a, aabb: warp_tightness(inverse_contraction(a["rate"], radius(a, aabb))),
                   warp=cylinder, warp_axes=warp_axes, display=("SINGLE_ARROW", lambda a: 1.0))


_warp("twist", "Twist", "Twists the operands around the local Z axis.",
      Param("rate", "float", 1.0, -1e3, 1e3, "rad/m", "twist per metre along Z"),
      "opTwist({p}, {rate})", lambda p, rate: op_twist(p, rate), _bound_around_z, "axis", _twist_cylinder, (0, 1, 2),
      _twist_lipschitz,
      # the inverse twist is as steep as the twist: the operand's field at the twisted point is at
      # least the distance over that; outside the cylinder, see warp_tightness
      lambda rate, rho: 1.0 / _twist_lipschitz(rate, rho),
      # every method agrees with sphere tracing up to a rate times the operands' radius of about 7
      # (slope 7.1), misses 0.1 to 0.6 % of the surface from 9 (studies/warp_rates.py)
      WARP_MAX_SLOPE["twist"])

_warp("bend", "Bend", "Bends the local X axis towards +Z.",
      Param("rate", "float", 0.5, -1e3, 1e3, "rad/m", "bend per metre along X"),
      "opBend({p}, {rate})", lambda p, rate: op_bend(p, rate), _bound_ball, "Y axis", _bend_cylinder, (0, 2, 1),
      _bend_lipschitz, _bend_inverse_contraction,
      # agreement up to a rate times the operands' radius of about 14 (slope 15), 0.2 to 1.3 % missed
      # from 19 (studies/warp_rates.py)
      WARP_MAX_SLOPE["bend"])


# ---- distance modifiers -------------------------------------------------------------

def _modifier(name, label, description, params, glsl, reference, grow, exact=True, weakness=""):
    return register(NodeKind(
        name=name, category=MODIFIER, label=label, description=description, params=tuple(params),
        glsl=glsl, exact=exact, weakness=weakness, reference=reference,
        bound_op=lambda a, boxes: expand(union_bounds(boxes), grow(a)), bound_grow=grow,
        min_children=1, max_children=None, has_space=False, display=("PLAIN_AXES", lambda p: 0.5)))


_modifier("round", "Round", "Grows the operands' surface outward by a radius, rounding edges.",
          [Param("radius", "float", 0.05, 0.0, 1e3, "m", "how far the surface grows")],
          "opRound({d}, {radius})", lambda d, radius: d - radius, lambda a: a["radius"],
          exact=False, weakness="exact for exact convex operands")
_modifier("onion", "Onion", "Turns the operands into a shell of the given thickness.",
          [Param("thickness", "float", 0.05, 0.0, 1e3, "m", "wall thickness")],
          "opOnion({d}, {thickness})", lambda d, thickness: np.abs(d) - 0.5 * thickness,
          lambda a: 0.5 * a["thickness"],
          exact=True)
