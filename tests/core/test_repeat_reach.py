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
    """min over explicit copies: the true distance to the repeated content. On an axis with a
    count the copies are the count's cells, centred (ids -h .. h, h = (count - 1) / 2, as
    op_repeat places them); endless axes take the cells -reach .. reach."""
    ops = ops or _scene((0.0, 0.0, 0.0)).objects[0].children
    flat = flatten(Scene(objects=ops))
    s = np.asarray(spacing, dtype=np.float64)
    ids = [np.zeros(1) if s[a] <= 0 else
           np.arange(count[a]) - 0.5 * (count[a] - 1) if count[a] > 0 else
           np.arange(-reach, reach + 1, dtype=np.float64) for a in range(3)]
    best = np.full(len(points), np.inf)
    for i in ids[0]:
        for j in ids[1]:
            for k in ids[2]:
                best = np.minimum(best, reference.evaluate(flat, points - np.array([i, j, k]) * s))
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


def test_counted_copies_of_crossing_content_are_a_bound_and_exact_near_them():
    """The same with a count on each axis (odd and even: the copies are centred): no copy is
    missed at the ends of the grid, none is added beyond them."""
    rng = np.random.default_rng(2)
    pts = rng.uniform(-4, 4, (4000, 3))
    pts[:, 2] = rng.uniform(-1, 1, 4000)
    spacing, count = (1.0, 1.0, 0.0), (3, 2, 0)
    field = reference.evaluate(_scene(spacing, count), pts)
    truth = brute_force(pts, spacing, count)
    assert np.all(field <= truth + 1e-9), "the field must never exceed the true distance"
    near = truth < 0.2
    assert near.sum() > 100 and np.allclose(field[near], truth[near], atol=1e-9), "exact near the surfaces"
    assert not np.allclose(truth, brute_force(pts, spacing, (0, 0, 0))), "the count limits the copies"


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
