"""Bounds that hold (numpy only): every operator that lowers or widens a field, over every bounded
kind with random parameters, with and without warps, non-uniform scale and bounds in map(): the
bound holds the solid, the field is at least the node's tightness times the distance to the
bound, a warp of negligible rate keeps the solid, and skipping by bounds keeps it too.

Found by this test: the ellipsoid's field was taken as exact, so round(0.3) of a 2 x 0.2 x 0.2
ellipsoid had solid points 0.8 m outside its box, a twist around it clamped a fifth of the solid
away, and with bounds on a sphere beside it hid part of it; an intersection's field lies up to
sqrt(2) below the distance to its box; a warp's tightness is also divided by the inverse warp's
slope.
"""
import numpy as np
import pytest

from addon.core.errors import SceneError
from addon.core import catalog, reference
from addon.core.flatten import flatten
from addon.core.scene import Scene, make_node

SEED = 12
# (kinds with a numpy twin: a custom node's code runs only in GLSL)
BOUNDED = [k.name for k in catalog.kinds("primitive") if k.name not in ("plane", "terrain") and k.has_twin]
WIDENING = ("round", "onion", "smooth_union", "smooth_subtraction", "intersection", "smooth_intersection")
WRAPS = ("none", "twist", "bend", "squash", "bounds")


def _draw(rng, p):
    """A value inside the parameter's range, sizes from 2 cm to 2 m."""
    lo = -3.0 if p.min is None else float(p.min)
    hi = 3.0 if p.max is None else float(p.max)
    if p.unit == "m":
        lo, hi = max(lo, 0.02), min(hi, 2.0)
    if p.type == "float":
        return float(rng.uniform(lo, min(hi, 3.0)))
    if p.type == "vec3":
        return tuple(float(v) for v in rng.uniform(max(lo, 0.05), min(hi, 2.0), 3))
    if p.type == "int":
        return int(rng.integers(int(max(lo, 1)), int(min(hi, 8)) + 1))
    return p.default


def _primitive(rng, kind, name):
    spec = catalog.get(kind)
    params = {p.name: _draw(rng, p) for p in spec.params}
    return make_node(name, kind, params, location=tuple(rng.uniform(-0.3, 0.3, 3)),
                     rotation_euler=tuple(rng.uniform(-3, 3, 3)))


def _widen(rng, op, a, b):
    r = float(rng.uniform(0.05, 0.5))
    if op == "round":
        return make_node("w", "round", {"radius": r}, children=[a])
    if op == "onion":
        return make_node("w", "onion", {"thickness": r}, children=[a])
    if op in ("smooth_union", "smooth_subtraction", "smooth_intersection"):
        return make_node("w", op, {"k": r}, children=[a, b])
    return make_node("w", op, children=[a, b])


def _tree(rng, kind, op, wrap):
    a = _primitive(rng, kind, "a")
    b = _primitive(rng, str(rng.choice(BOUNDED)), "b")
    w = _widen(rng, op, a, b)
    if wrap == "twist":
        return make_node("t", "twist", {"rate": float(rng.uniform(-1.0, 1.0))}, children=[w])
    if wrap == "bend":
        return make_node("t", "bend", {"rate": float(rng.uniform(-0.3, 0.3))}, children=[w])
    if wrap == "squash":          # a non-uniformly scaled frame around it
        return make_node("t", "elongate", {"size": (0, 0, 0)}, children=[w],
                         scale=tuple(float(v) for v in rng.uniform(0.3, 2.0, 3)))
    return w


def _points(rng, box, n=20000):
    lo, hi = box
    c, h = 0.5 * (lo + hi), 0.5 * (hi - lo) + 0.5
    return c + rng.uniform(-1.6, 1.6, (n, 3)) * h


def _check(tree, rng, bounds_in_map=False):
    flat = flatten(Scene(objects=(tree,)))
    root = flat.roots[0]
    assert root.bound is not None
    p = _points(rng, root.bound)
    f = reference.evaluate(flat, p)
    box = reference.box_distance(p, root.bound)
    inside = f <= 0
    assert np.all(box[inside] <= 1e-6), f"solid outside its bound by {box[inside].max():.4f}"
    outside = box > 0
    slack = f[outside] - root.tightness * box[outside]
    assert slack.min() >= -1e-6, (f"field below tightness {root.tightness:.4f} times the distance to the "
                                  f"bound by {-slack.min():.4g}")
    if bounds_in_map:
        beside = make_node("ball", "sphere", {"radius": 0.3},
                           location=tuple(root.bound[1] + 0.5))
        both = flatten(Scene(objects=(tree, beside)))
        q = _points(rng, both.bound)
        with_b, without = reference.evaluate(both, q, bounds=True), reference.evaluate(both, q)
        assert np.array_equal(with_b <= 0, without <= 0), "bounds in map() changed the solid"
    return inside.sum()


@pytest.mark.parametrize("op", WIDENING)
@pytest.mark.parametrize("wrap", WRAPS)
def test_widening_operators_keep_bound_and_tightness_over_every_kind(op, wrap):
    rng = np.random.default_rng(SEED + WIDENING.index(op) * 31 + WRAPS.index(wrap))
    solid = 0
    for kind in BOUNDED:
        for _ in range(3):
            try:
                solid += _check(_tree(rng, kind, op, "none" if wrap == "bounds" else wrap), rng,
                                bounds_in_map=(wrap == "bounds"))
            except SceneError as e:      # a warp steeper than its kind allows over these operands
                assert str(e).startswith("object ") and "\n" not in str(e)
    assert solid > 1000, "the samples must meet the solids"


def test_every_primitive_is_at_least_its_tightness_times_the_distance_to_its_box():
    rng = np.random.default_rng(SEED)
    for kind in BOUNDED:
        for _ in range(10):
            tree = _primitive(rng, kind, "a")
            _check(make_node("s", "elongate", {"size": (0, 0, 0)}, children=[tree],
                             scale=tuple(float(v) for v in rng.uniform(0.3, 2.0, 3))), rng)


def test_the_thin_rounded_ellipsoid_of_the_issue():
    """round(0.3) of a 2 x 0.2 x 0.2 ellipsoid: its box holds it, a twist of negligible rate keeps
    all of its solid, and bounds in map() beside a sphere keep it too."""
    rng = np.random.default_rng(SEED)
    ell = make_node("e", "ellipsoid", {"size": (2.0, 0.2, 0.2)})
    rounded = make_node("r", "round", {"radius": 0.3}, children=[ell])
    twisted = make_node("t", "twist", {"rate": 1e-4}, children=[rounded])
    flat = flatten(Scene(objects=(rounded,)))
    assert flat.roots[0].tightness == pytest.approx(2 * 0.1 / 1.01)
    p = rng.uniform(-1, 1, (60000, 3)) * (1.5, 0.6, 0.6)
    plain = reference.evaluate(flat, p) <= 0
    assert plain.sum() > 1000
    assert np.array_equal(reference.evaluate(flatten(Scene(objects=(twisted,))), p) <= 0, plain)
    _check(rounded, rng, bounds_in_map=True)
    _check(twisted, rng, bounds_in_map=True)
