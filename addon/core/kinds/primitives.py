"""Primitive node kinds: parameters, GLSL call, numpy twin (the test oracle) and local bounds.

Every numpy function mirrors its GLSL namesake in shaders/lib/sdf.glsl line for line,
on (N, 3) float64 points. Sizes are full extents; Z is up.
"""
from __future__ import annotations

import math

import numpy as np

from ..catalog import PRIMITIVE, NodeKind, Param, register


def _len(v):
    return np.sqrt(np.sum(v * v, axis=-1))


def _len2(x, y):
    return np.sqrt(x * x + y * y)


def _clamp(x, lo, hi):
    return np.minimum(np.maximum(x, lo), hi)


def _sign(x):
    """The GLSL sgn(): -1 below zero, +1 otherwise (never 0, so degenerate shapes stay shapes)."""
    return np.where(x < 0.0, -1.0, 1.0)


def _box_aabb(half):
    h = tuple(float(v) for v in half)
    return (tuple(-v for v in h), h)


# ---- numpy twins -------------------------------------------------------------

def sd_sphere(p, radius):
    return _len(p) - radius


def sd_box(p, b):
    q = np.abs(p) - np.asarray(b, dtype=np.float64)
    return _len(np.maximum(q, 0.0)) + np.minimum(np.max(q, axis=-1), 0.0)


def sd_round_box(p, b, r):
    b = np.asarray(b, dtype=np.float64)
    r = min(max(r, 0.0), float(np.min(b)))
    return sd_box(p, b - r) - r


def sd_torus(p, R, r):
    return _len2(_len2(p[:, 0], p[:, 1]) - R, p[:, 2]) - r


def sd_capsule(p, r, h):
    a = max(0.5 * h - r, 0.0)
    q = p.copy()
    q[:, 2] -= _clamp(q[:, 2], -a, a)
    return _len(q) - r


def sd_cylinder(p, r, h):
    dx = np.abs(_len2(p[:, 0], p[:, 1])) - r
    dy = np.abs(p[:, 2]) - 0.5 * h
    return np.minimum(np.maximum(dx, dy), 0.0) + _len2(np.maximum(dx, 0.0), np.maximum(dy, 0.0))


def sd_capped_cone(p, hh, r1, r2):
    qx = _len2(p[:, 0], p[:, 1])
    qy = p[:, 2]
    k1 = np.array([r2, hh])
    k2 = np.array([r2 - r1, 2.0 * hh])
    cax = qx - np.minimum(qx, np.where(qy < 0.0, r1, r2))
    cay = np.abs(qy) - hh
    k2d = max(float(k2 @ k2), 1e-30)
    tt = _clamp(((k1[0] - qx) * k2[0] + (k1[1] - qy) * k2[1]) / k2d, 0.0, 1.0)
    cbx = qx - k1[0] + k2[0] * tt
    cby = qy - k1[1] + k2[1] * tt
    s = np.where((cbx < 0.0) & (cay < 0.0), -1.0, 1.0)
    return s * np.sqrt(np.minimum(cax * cax + cay * cay, cbx * cbx + cby * cby))


def sd_cone(p, r, h):
    return sd_capped_cone(p, 0.5 * h, r, 0.0)


def sd_plane(p):
    return p[:, 2].copy()


def sd_box_frame(p, b, e):
    b = np.asarray(b, dtype=np.float64)
    e = min(max(e, 0.0), float(np.min(b)))
    p = np.abs(p) - b
    q = np.abs(p + e) - e

    def part(x, y, z):
        v = np.stack([x, y, z], axis=-1)
        return _len(np.maximum(v, 0.0)) + np.minimum(np.maximum(x, np.maximum(y, z)), 0.0)

    return np.minimum(np.minimum(part(p[:, 0], q[:, 1], q[:, 2]), part(q[:, 0], p[:, 1], q[:, 2])),
                      part(q[:, 0], q[:, 1], p[:, 2]))


def sd_capped_torus(p, R, r, a):
    sc = (math.sin(a), math.cos(a))
    px = np.abs(p[:, 0])
    py = p[:, 1]
    k = np.where(sc[1] * px > sc[0] * py, px * sc[0] + py * sc[1], _len2(px, py))
    dd = px * px + py * py + p[:, 2] ** 2
    return np.sqrt(np.maximum(dd + R * R - 2.0 * R * k, 0.0)) - r


def sd_link(p, le, R, r):
    qy = np.maximum(np.abs(p[:, 1]) - 0.5 * le, 0.0)
    return _len2(_len2(p[:, 0], qy) - R, p[:, 2]) - r


def sd_round_cone(p, h, r1, r2):
    qx = _len2(p[:, 0], p[:, 1])
    qy = p[:, 2] + 0.5 * h
    b = (r1 - r2) / max(h, 1e-30)
    if abs(b) >= 1.0:
        return (_len2(qx, qy) - r1) if r1 >= r2 else (_len2(qx, qy - h) - r2)
    a = math.sqrt(1.0 - b * b)
    k = -b * qx + a * qy
    return np.where(k < 0.0, _len2(qx, qy) - r1,
                    np.where(k > a * h, _len2(qx, qy - h) - r2, qx * a + qy * b - r1))


def sd_ellipsoid(p, r):
    r = np.maximum(np.asarray(r, dtype=np.float64), 1e-6)
    k0 = _len(p / r)
    k1 = np.maximum(_len(p / (r * r)), 1e-300)
    return np.where(k0 < 1.0, (k0 - 1.0) * float(np.min(r)), k0 * (k0 - 1.0) / k1)


def sd_octahedron(p, s):
    p = np.abs(p)
    m = p.sum(axis=-1) - s
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    c1 = 3.0 * x < m
    c2 = ~c1 & (3.0 * y < m)
    c3 = ~c1 & ~c2 & (3.0 * z < m)
    q = np.where(c1[:, None], p, np.where(c2[:, None], p[:, [1, 2, 0]], p[:, [2, 0, 1]]))
    k = _clamp(0.5 * (q[:, 2] - q[:, 1] + s), 0.0, s)
    inner = _len(np.stack([q[:, 0], q[:, 1] - s + k, q[:, 2] - k], axis=-1))
    return np.where(c1 | c2 | c3, inner, m * 0.57735027)


def sd_hex_prism(p, ra, h):
    kx, ky, kz = -0.8660254038, 0.5, 0.5773502692
    p = np.abs(p)
    dotk = np.minimum(kx * p[:, 0] + ky * p[:, 1], 0.0)
    px = p[:, 0] - 2.0 * dotk * kx
    py = p[:, 1] - 2.0 * dotk * ky
    dx = _len2(px - _clamp(px, -kz * ra, kz * ra), py - ra) * _sign(py - ra)
    dy = p[:, 2] - 0.5 * h
    return np.minimum(np.maximum(dx, dy), 0.0) + _len2(np.maximum(dx, 0.0), np.maximum(dy, 0.0))


def sd_equilateral_triangle(px, py, r):
    k = 1.7320508076
    px = np.abs(px) - r
    py = py + r / k
    fold = px + k * py > 0.0
    nx = np.where(fold, (px - k * py) * 0.5, px)
    ny = np.where(fold, (-k * px - py) * 0.5, py)
    nx = nx - _clamp(nx, -2.0 * r, 0.0)
    return -_len2(nx, ny) * _sign(ny)


def op_extrude(p, d2, h):
    wx = d2
    wy = np.abs(p[:, 2]) - 0.5 * h
    return np.minimum(np.maximum(wx, wy), 0.0) + _len2(np.maximum(wx, 0.0), np.maximum(wy, 0.0))


def sd_tri_prism(p, s, h):
    return op_extrude(p, sd_equilateral_triangle(p[:, 0], p[:, 1], 0.5 * s), h)


def sd_pyramid(p, b, h):
    b = max(b, 1e-12)
    ux, uy, uz = p[:, 0] / b, p[:, 1] / b, (p[:, 2] + 0.5 * h) / b
    hu = h / b
    m2 = hu * hu + 0.25
    ax, ay = np.abs(ux), np.abs(uy)
    swap = ay > ax
    x = np.where(swap, ay, ax) - 0.5
    y = np.where(swap, ax, ay) - 0.5
    qx = y
    qy = hu * uz - 0.5 * x
    qz = hu * x + 0.5 * uz
    s = np.maximum(-qx, 0.0)
    t = _clamp((qy - 0.5 * y) / (m2 + 0.25), 0.0, 1.0)
    a = m2 * (qx + s) ** 2 + qy * qy
    c = m2 * (qx + 0.5 * t) ** 2 + (qy - m2 * t) ** 2
    d2 = np.where(np.minimum(qy, -qx * m2 - qy * 0.5) > 0.0, 0.0, np.minimum(a, c))
    return np.sqrt((d2 + qz * qz) / m2) * _sign(np.maximum(qz, -uz)) * b


def sd_solid_angle(p, a, ra):
    cx, cy = math.sin(a), math.cos(a)
    qx = _len2(p[:, 0], p[:, 1])
    qy = p[:, 2]
    l = _len2(qx, qy) - ra
    t = _clamp(qx * cx + qy * cy, 0.0, ra)
    m = _len2(qx - cx * t, qy - cy * t)
    return np.maximum(l, m * _sign(cy * qx - cx * qy))


def sd_rhombus(p, la, lb, h, ra):
    p = np.abs(p)
    bb = max(la * la + lb * lb, 1e-30)
    nd = la * (la - 2.0 * p[:, 0]) - lb * (lb - 2.0 * p[:, 1])
    f = _clamp(nd / bb, -1.0, 1.0)
    ex = p[:, 0] - 0.5 * la * (1.0 - f)
    ey = p[:, 1] - 0.5 * lb * (1.0 + f)
    qx = _len2(ex, ey) * _sign(p[:, 0] * lb + p[:, 1] * la - la * lb) - ra
    qy = p[:, 2] - h
    return np.minimum(np.maximum(qx, qy), 0.0) + _len2(np.maximum(qx, 0.0), np.maximum(qy, 0.0))


def sd_cut_sphere(p, r, c):
    c = min(max(c, -r), r)
    w = math.sqrt(max(r * r - c * c, 0.0))
    qx = _len2(p[:, 0], p[:, 1])
    qy = p[:, 2]
    s = np.maximum((c - r) * qx * qx + w * w * (c + r - 2.0 * qy), c * qx - w * qy)
    return np.where(s < 0.0, _len2(qx, qy) - r, np.where(qx < w, c - qy, _len2(qx - w, qy - c)))


def sd_cut_hollow_sphere(p, r, c, t):
    c = min(max(c, -r), r)
    w = math.sqrt(max(r * r - c * c, 0.0))
    qx = _len2(p[:, 0], p[:, 1])
    qy = p[:, 2]
    return np.where(c * qx < w * qy, _len2(qx - w, qy - c), np.abs(_len2(qx, qy) - r)) - 0.5 * t


# ---- catalog entries ---------------------------------------------------------

_LENGTHS = {
    "radius": "radius of the shape",
    "height": "height along the shape's local Z",
    "major_radius": "radius of the ring's centre line",
    "minor_radius": "radius of the tube around the centre line",
    "radius_bottom": "radius at the bottom end (local -Z)",
    "radius_top": "radius at the top end (local +Z)",
}


def _m(name, default, lo=0.0, hi=1e4, desc=""):
    return Param(name, "float", default, lo, hi, "m", desc or _LENGTHS.get(name, ""))


def _v(name, default, lo=0.0, hi=1e4, desc=""):
    return Param(name, "vec3", tuple(default), lo, hi, "m", desc)


def _rad(name, default, lo=0.0, hi=math.pi, desc=""):
    return Param(name, "float", default, lo, hi, "rad", desc)


def _prim(name, label, description, params, glsl, reference, aabb, exact=True, weakness="",
          display=("SPHERE", lambda p: 1.0), lipschitz=None, tightness=None, absorb_scale=None, invariant_axes=(),
          absorb_as=None, aspect=None):
    return register(NodeKind(
        name=name, category=PRIMITIVE, label=label, description=description,
        params=tuple(params), glsl=glsl, exact=exact, weakness=weakness,
        reference=reference, aabb=aabb, display=display, lipschitz=lipschitz, tightness=tightness,
        absorb_scale=absorb_scale, invariant_axes=invariant_axes, absorb_as=absorb_as,
        aspect=aspect))


def _scaled_size(a, s):
    """A box or an ellipsoid scaled along its axes: the same kind, its extents times the factors."""
    return {**a, "size": tuple(float(v) for v in np.asarray(a["size"], dtype=np.float64) * s)}


def _sphere_as_ellipsoid(a, s):
    """A sphere scaled unevenly along its axes: the ellipsoid of those radii (whose field, Quilez's
    estimate, stays near the distance where the sphere's times the smallest factor would not)."""
    return {"size": tuple(float(2.0 * a["radius"] * v) for v in np.asarray(s, dtype=np.float64))}


def _size_aspect(a) -> float:
    """The longest extent over the shortest (an ellipsoid's aspect)."""
    s = np.abs(np.asarray(a["size"], dtype=np.float64))
    return float(s.max() / s.min()) if s.min() > 0 else (math.inf if s.max() > 0 else 1.0)


def _plane_scaled(a, s):
    """The ground plane under any axis-aligned scale is the same plane."""
    return dict(a)


def _scaled_along_z(a, s):
    """A shape of revolution about Z (cylinder, cone) scaled equally across its axis and by another
    factor along it: the same kind, its radius and height scaled; None for unequal factors across."""
    if abs(s[0] - s[1]) > 1e-6 * max(s[0], s[1]):
        return None
    r = 0.5 * (s[0] + s[1])
    return {**a, "radius": float(a["radius"] * r), "height": float(a["height"] * s[2])}


def ellipsoid_tightness(a, _aabb=None) -> float:
    """A lower bound on Quilez's estimate k0 (k0 - 1) / k1 over the distance. The distance is at
    most |p| (k0 - 1) / k0 (to the surface point p / k0), so the ratio is at least
    k0^2 / (k1 |p|) = sum(w a) / sqrt(sum(w a^2)) with w_i = u_i^2 along the direction u and
    a_i = 1 / r_i^2; for a given mean of a, mass at the extremes maximises the second moment, so the
    least value is 2 sqrt(a_min a_max) / (a_min + a_max) = 2 r_min r_max / (r_min^2 + r_max^2)
    (0.198 for a 10:1 ellipsoid, whose sampled least ratio is 0.204)."""
    r = np.maximum(0.5 * np.asarray(a["size"], dtype=np.float64), 1e-6)
    lo, hi = float(r.min()), float(r.max())
    return 2.0 * lo * hi / (lo * lo + hi * hi)


_prim("sphere", "Sphere", "A ball of the given radius.",
      [_m("radius", 0.5, desc="radius")],
      "sdSphere({p}, {radius})",
      lambda p, radius: sd_sphere(p, radius),
      lambda a: _box_aabb((a["radius"],) * 3),
      display=("SPHERE", lambda a: a["radius"]), absorb_scale=_sphere_as_ellipsoid, absorb_as="ellipsoid")

_prim("box", "Box", "An axis-aligned box; size is the full extent along X, Y, Z.",
      [_v("size", (1.0, 1.0, 1.0), desc="full extents")],
      "sdBox({p}, 0.5 * {size})",
      lambda p, size: sd_box(p, 0.5 * np.asarray(size)),
      lambda a: _box_aabb(0.5 * np.asarray(a["size"])),
      display=("CUBE", lambda a: 0.5 * max(a["size"])), absorb_scale=_scaled_size)

_prim("round_box", "Rounded Box", "A box whose edges are rounded by a radius (within the size).",
      [_v("size", (1.0, 1.0, 1.0), desc="full extents"), _m("radius", 0.1, desc="edge radius")],
      "sdRoundBox({p}, 0.5 * {size}, {radius})",
      lambda p, size, radius: sd_round_box(p, 0.5 * np.asarray(size), radius),
      lambda a: _box_aabb(0.5 * np.asarray(a["size"])),
      display=("CUBE", lambda a: 0.5 * max(a["size"])))

_prim("torus", "Torus", "A ring in the local XY plane.",
      [_m("major_radius", 0.5, desc="ring radius"), _m("minor_radius", 0.15, desc="tube radius")],
      "sdTorus({p}, {major_radius}, {minor_radius})",
      lambda p, major_radius, minor_radius: sd_torus(p, major_radius, minor_radius),
      lambda a: _box_aabb((a["major_radius"] + a["minor_radius"],) * 2 + (a["minor_radius"],)),
      display=("CIRCLE", lambda a: a["major_radius"]))

_prim("capsule", "Capsule", "A cylinder with hemispherical caps along Z; height is tip to tip.",
      [_m("radius", 0.25), _m("height", 1.0, desc="full height, tip to tip")],
      "sdCapsule({p}, {radius}, {height})",
      lambda p, radius, height: sd_capsule(p, radius, height),
      lambda a: _box_aabb((a["radius"], a["radius"], max(0.5 * a["height"], a["radius"]))),
      display=("SINGLE_ARROW", lambda a: 0.5 * a["height"]))

_prim("cylinder", "Cylinder", "A capped cylinder along Z.",
      [_m("radius", 0.5), _m("height", 1.0, desc="full height")],
      "sdCylinder({p}, {radius}, {height})",
      lambda p, radius, height: sd_cylinder(p, radius, height),
      lambda a: _box_aabb((a["radius"], a["radius"], 0.5 * a["height"])),
      display=("SINGLE_ARROW", lambda a: 0.5 * a["height"]), absorb_scale=_scaled_along_z)

_prim("cone", "Cone", "A cone along Z: base radius at -height/2, apex at +height/2.",
      [_m("radius", 0.5, desc="base radius"), _m("height", 1.0, desc="full height")],
      "sdCone({p}, {radius}, {height})",
      lambda p, radius, height: sd_cone(p, radius, height),
      lambda a: _box_aabb((a["radius"], a["radius"], 0.5 * a["height"])),
      display=("CONE", lambda a: max(a["radius"], 0.5 * a["height"])), absorb_scale=_scaled_along_z)

_prim("plane", "Ground Plane", "The local XY plane, solid below; unbounded.",
      [],
      "sdPlane({p})",
      lambda p: sd_plane(p),
      lambda a: None, invariant_axes=(0, 1), absorb_scale=_plane_scaled,
      display=("PLAIN_AXES", lambda a: 1.0))

_prim("box_frame", "Box Frame", "The twelve edges of a box, as bars of a given thickness.",
      [_v("size", (1.0, 1.0, 1.0), desc="full extents"), _m("thickness", 0.1, desc="bar width")],
      "sdBoxFrame({p}, 0.5 * {size}, 0.5 * {thickness})",
      lambda p, size, thickness: sd_box_frame(p, 0.5 * np.asarray(size), 0.5 * thickness),
      lambda a: _box_aabb(0.5 * np.asarray(a["size"])),
      display=("CUBE", lambda a: 0.5 * max(a["size"])))

_prim("capped_torus", "Capped Torus", "An arc of a torus in the XY plane, symmetric about +Y.",
      [_m("major_radius", 0.5), _m("minor_radius", 0.1), _rad("angle", 2.0, desc="half aperture")],
      "sdCappedTorus({p}, {major_radius}, {minor_radius}, {angle})",
      lambda p, major_radius, minor_radius, angle: sd_capped_torus(p, major_radius, minor_radius, angle),
      lambda a: _box_aabb((a["major_radius"] + a["minor_radius"],) * 2 + (a["minor_radius"],)),
      display=("CIRCLE", lambda a: a["major_radius"]))

_prim("link", "Chain Link", "A chain link in the XY plane, elongated along Y.",
      [_m("length", 0.5, desc="straight part"), _m("major_radius", 0.3), _m("minor_radius", 0.08)],
      "sdLink({p}, {length}, {major_radius}, {minor_radius})",
      lambda p, length, major_radius, minor_radius: sd_link(p, length, major_radius, minor_radius),
      lambda a: _box_aabb((a["major_radius"] + a["minor_radius"],
                           0.5 * a["length"] + a["major_radius"] + a["minor_radius"],
                           a["minor_radius"])),
      display=("CIRCLE", lambda a: a["major_radius"] + 0.5 * a["length"]))

_prim("capped_cone", "Capped Cone", "A truncated cone along Z with a bottom and a top radius.",
      [_m("height", 1.0), _m("radius_bottom", 0.5), _m("radius_top", 0.2)],
      "sdCappedCone({p}, 0.5 * {height}, {radius_bottom}, {radius_top})",
      lambda p, height, radius_bottom, radius_top: sd_capped_cone(p, 0.5 * height, radius_bottom, radius_top),
      lambda a: _box_aabb((max(a["radius_bottom"], a["radius_top"]),) * 2 + (0.5 * a["height"],)),
      display=("CONE", lambda a: max(a["radius_bottom"], 0.5 * a["height"])))

_prim("round_cone", "Round Cone", "Two spheres joined by their tangent cone; height between centres.",
      [_m("height", 1.0, desc="between the sphere centres"), _m("radius_bottom", 0.4), _m("radius_top", 0.15)],
      "sdRoundCone({p}, {height}, {radius_bottom}, {radius_top})",
      lambda p, height, radius_bottom, radius_top: sd_round_cone(p, height, radius_bottom, radius_top),
      # both spheres, whichever is larger: when one radius exceeds the other by the height or
      # more, the shape is that sphere alone, which can reach past the other end
      lambda a: (lambda r, h, r1, r2: ((-r, -r, min(-0.5 * h - r1, 0.5 * h - r2)),
                                       (r, r, max(0.5 * h + r2, -0.5 * h + r1))))(
          max(a["radius_bottom"], a["radius_top"]), a["height"], a["radius_bottom"], a["radius_top"]),
      display=("CONE", lambda a: max(a["radius_bottom"], 0.5 * a["height"])))

_prim("ellipsoid", "Ellipsoid", "An ellipsoid; size is the full extent along X, Y, Z.",
      [_v("size", (1.0, 0.6, 0.4), desc="full extents")],
      "sdEllipsoid({p}, 0.5 * {size})",
      lambda p, size: sd_ellipsoid(p, 0.5 * np.asarray(size)),
      lambda a: _box_aabb(0.5 * np.asarray(a["size"])),
      exact=False, weakness="below the true distance everywhere, but steeper than 1 near the rim of a "
                             "thin ellipsoid and far below it inside; outside at least 2 r_min r_max / "
                             "(r_min^2 + r_max^2) of the distance",
      tightness=ellipsoid_tightness, aspect=_size_aspect,
      display=("SPHERE", lambda a: 0.5 * max(a["size"])), absorb_scale=_scaled_size)

_prim("octahedron", "Octahedron", "A regular octahedron; radius is centre to vertex.",
      [_m("radius", 0.6)],
      "sdOctahedron({p}, {radius})",
      lambda p, radius: sd_octahedron(p, radius),
      lambda a: _box_aabb((a["radius"],) * 3),
      display=("SPHERE", lambda a: a["radius"]))

_prim("hex_prism", "Hexagonal Prism", "A hexagonal prism along Z; radius is the apothem.",
      [_m("radius", 0.4, desc="apothem (inradius)"), _m("height", 1.0)],
      "sdHexPrism({p}, {radius}, {height})",
      lambda p, radius, height: sd_hex_prism(p, radius, height),
      lambda a: _box_aabb((a["radius"] * 1.1547005384, a["radius"] * 1.1547005384, 0.5 * a["height"])),
      display=("CIRCLE", lambda a: a["radius"]))

_prim("tri_prism", "Triangular Prism", "A prism along Z with an equilateral cross-section.",
      [_m("side", 0.8, desc="side of the triangle"), _m("height", 1.0)],
      "sdTriPrism({p}, {side}, {height})",
      lambda p, side, height: sd_tri_prism(p, side, height),
      lambda a: _box_aabb((0.5 * a["side"], a["side"] / math.sqrt(3.0), 0.5 * a["height"])),
      display=("CIRCLE", lambda a: 0.5 * a["side"]))

_prim("pyramid", "Pyramid", "A square pyramid: base at -height/2, apex at +height/2.",
      [_m("base", 1.0, desc="side of the square base"), _m("height", 1.0)],
      "sdPyramid({p}, {base}, {height})",
      lambda p, base, height: sd_pyramid(p, base, height),
      lambda a: _box_aabb((0.5 * a["base"], 0.5 * a["base"], 0.5 * a["height"])),
      display=("CONE", lambda a: max(0.5 * a["base"], 0.5 * a["height"])))

_prim("solid_angle", "Solid Angle", "The part of a ball inside a cone around +Z, apex at the origin.",
      [_rad("angle", 0.6, desc="half angle of the cone"), _m("radius", 0.8)],
      "sdSolidAngle({p}, {angle}, {radius})",
      lambda p, angle, radius: sd_solid_angle(p, angle, radius),
      lambda a: _box_aabb((a["radius"],) * 3),
      display=("CONE", lambda a: a["radius"]))

_prim("rhombus", "Rhombus", "A rounded rhombic slab in the XY plane.",
      [_m("size_x", 1.0, desc="diagonal along X"), _m("size_y", 0.6, desc="diagonal along Y"),
       _m("height", 0.2, desc="thickness along Z"), _m("radius", 0.05, desc="edge rounding")],
      "sdRhombus({p}, 0.5 * {size_x}, 0.5 * {size_y}, 0.5 * {height}, {radius})",
      lambda p, size_x, size_y, height, radius: sd_rhombus(p, 0.5 * size_x, 0.5 * size_y, 0.5 * height, radius),
      lambda a: _box_aabb((0.5 * a["size_x"] + a["radius"], 0.5 * a["size_y"] + a["radius"], 0.5 * a["height"])),
      display=("CUBE", lambda a: 0.5 * max(a["size_x"], a["size_y"])))

_prim("cut_sphere", "Cut Sphere", "A ball cut by the plane z = cut; the cap above the plane is kept.",
      [_m("radius", 0.5), _m("cut", 0.2, lo=-1e4, desc="height of the cutting plane")],
      "sdCutSphere({p}, {radius}, {cut})",
      lambda p, radius, cut: sd_cut_sphere(p, radius, cut),
      lambda a: (lambda r, c: ((-r, -r, c), (r, r, r)))(a["radius"], min(a["radius"], max(a["cut"], -a["radius"]))),
      display=("SPHERE", lambda a: a["radius"]))

_prim("cut_hollow_sphere", "Bowl", "A spherical shell cut by the plane z = cut: a bowl.",
      [_m("radius", 0.5), _m("cut", 0.2, lo=-1e4, desc="height of the cutting plane"),
       _m("thickness", 0.05, desc="wall thickness")],
      "sdCutHollowSphere({p}, {radius}, {cut}, {thickness})",
      lambda p, radius, cut, thickness: sd_cut_hollow_sphere(p, radius, cut, thickness),
      lambda a: _box_aabb((a["radius"] + 0.5 * a["thickness"],) * 3),
      display=("SPHERE", lambda a: a["radius"]))
