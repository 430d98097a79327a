"""Repetition whose operands cross their cell: the field sees the neighbouring cells and stays a
bound (never above the true distance to the repeated shapes), and is exact where content fits."""
import numpy as np

from addon.core import codegen, reference
from addon.core.flatten import flatten
from addon.core.scene import Scene, make_node


def _scene(spacing, count=(0, 0, 0)):
    return Scene(objects=(make_node("grid", "repeat", {"spacing": spacing, "count": count}, children=[
        make_node("bar", "box", {"size": (1.6, 0.2, 0.2)}, rotation_euler=(0, 0, 0.4)),
        make_node("ball", "sphere", {"radius": 0.45}, location=(0.45, 0.3, 0.2))]),))


def brute_force(points, spacing, count, reach=6, ops=None):
    """min over many explicit copies: the true distance to the repeated content."""
    ops = ops or _scene((0.0, 0.0, 0.0)).objects[0].children
    single = Scene(objects=ops)
    flat = flatten(single)
    s = np.asarray(spacing)
    best = np.full(len(points), np.inf)
    rng = [range(-reach, reach + 1) if s[i] > 0 else range(1) for i in range(3)]
    for i in rng[0]:
        for j in rng[1]:
            for k in rng[2]:
                off = np.array([i, j, k]) * s
                if any(count[a] >= 1 and abs(int((i, j, k)[a]) + 0.5 * (count[a] - 1) % 1 * 0) > 0.5 * (count[a] - 1) + 1e-9
                       for a in range(3) if count[a] > 0):
                    continue
                best = np.minimum(best, reference.evaluate(flat, points - off))
    return best


def test_reach_comes_from_the_bound_and_is_structure():
    flat = flatten(_scene((1.0, 1.0, 0.0)))
    rep = flat.nodes[0]
    assert rep.reach[0] >= 1 and rep.reach[1] >= 1 and rep.reach[2] == 0
    assert 0.2 < rep.cell_bound < 1.5
    fits = flatten(_scene((4.0, 4.0, 0.0))).nodes[0]
    assert fits.reach == (0, 0, 0)
    assert codegen.generate(_scene((1.0, 1.0, 0.0))).topology != codegen.generate(_scene((4.0, 4.0, 0.0))).topology


def test_crossing_content_field_is_a_bound_and_close_to_exact():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-3, 3, (4000, 3))
    pts[:, 2] = rng.uniform(-1, 1, 4000)
    spacing = (1.0, 1.0, 0.0)
    field = reference.evaluate(_scene(spacing), pts)
    truth = brute_force(pts, spacing, (0, 0, 0))
    assert np.all(field <= truth + 1e-9), "the field must never exceed the true distance"
    near = truth < 0.2
    assert np.allclose(field[near], truth[near], atol=1e-9), "exact near the surfaces"


def test_symmetric_content_that_fits_is_exact_with_one_cell():
    """Operands mirror-symmetric in their cell: the nearest cell alone is the exact distance
    (for asymmetric operands that fit, it is not: the catalog says so)."""
    ops = (make_node("tile", "box", {"size": (0.9, 0.6, 0.3)}), make_node("knob", "sphere", {"radius": 0.3},
                                                                        location=(0, 0, 0.3)))
    scene = Scene(objects=(make_node("grid", "repeat", {"spacing": (1.0, 1.0, 0.0), "count": (0, 0, 0)},
                                     children=ops),))
    assert flatten(scene).nodes[0].reach == (0, 0, 0)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-3, 3, (3000, 3))
    assert np.allclose(reference.evaluate(scene, pts), brute_force(pts, (1.0, 1.0, 0.0), (0, 0, 0), 3, ops))
