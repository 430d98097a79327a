"""Bounds of subtrees (numpy only): a random tree's bounds hold its solid and, in map(), keep the
field; unbounded subtrees (planes, terrains, endless repetition) say so."""
import numpy as np
from hypothesis import example, given, settings, strategies as st

from addon.core import catalog, reference
from addon.core.errors import SceneError
from addon.core.flatten import flatten
from addon.core.scene import Scene, make_node

# kinds whose field can lie further below the true distance than their bound's box does: step
# factors (twist, bend, flutes; a sampled grid's 1/sqrt(3), whose field outside its box is the way
# to the box times it), the ellipsoid's estimate, and intersections (max of the operands' distances,
# while their bound is the overlap of the operands' boxes)
UNDERESTIMATING = {"ellipsoid", "twist", "bend", "flutes", "intersection", "smooth_intersection"} | \
    {k.name for k in catalog.kinds("primitive") if k.grid is not None}
# every bounded primitive with a numpy twin (plane and terrain are unbounded: see the test below; a
# custom node's code runs only in GLSL)
safe_kinds = st.sampled_from([k.name for k in catalog.kinds("primitive")
                              if k.name not in ("plane", "terrain") and k.has_twin])


@st.composite
def bounded_tree(draw, depth=0):
    if depth >= 3 or draw(st.integers(0, 2)) == 0:
        kind = draw(safe_kinds)
        return make_node(f"n{draw(st.integers(0, 10**9))}", kind,
                         location=tuple(draw(st.floats(-3, 3)) for _ in range(3)),
                         rotation_euler=tuple(draw(st.floats(-3, 3)) for _ in range(3)),
                         scale=(draw(st.sampled_from([0.3, 1.0, 2.0])),) * 3)
    op = draw(st.sampled_from(["union", "union", "subtraction", "intersection", "smooth_union",
                               "smooth_subtraction", "smooth_intersection", "round", "onion", "repeat", "mirror",
                               "polar_repeat", "elongate", "twist", "bend", "flutes"]))
    k = draw(st.floats(0.0, 0.6))
    params = {"smooth_union": {"k": k}, "smooth_subtraction": {"k": k}, "smooth_intersection": {"k": k},
              "round": {"radius": 0.1}, "onion": {"thickness": 0.1},
              "repeat": {"spacing": (6.0, 0.0, 0.0), "count": (3, 0, 0)},
              "mirror": {"axes": (True, False, False)}, "polar_repeat": {"count": draw(st.integers(2, 8))},
              "elongate": {"size": (0.6, 0.0, 0.3)}, "twist": {"rate": draw(st.floats(-1.5, 1.5))},
              "bend": {"rate": draw(st.floats(-0.6, 0.6))}}.get(op, {})
    kids = [draw(bounded_tree(depth + 1)) for _ in range(draw(st.integers(1, 4)))]
    return make_node(f"o{draw(st.integers(0, 10**9))}", op, params,
                     location=tuple(draw(st.floats(-1, 1)) for _ in range(3)), children=kids)


# The example a fresh clone drew (random profile, seed 8): a twist around an ellipsoid and a bent
# sphere. Bounds in map() skip the ellipsoid's union where its box is farther than the sphere, and
# the box distance that stands in for it is larger than the ellipsoid's own (underestimating)
# field: the field near the surface changed, though the solid did not.
FRESH_CLONE_FAILURE = make_node("o0", "twist", {"rate": 1.0}, location=(0.0, 1.0, 0.0), children=[
    make_node("o1", "union", children=[
        make_node("o2", "bend", {"rate": 0.0}, location=(0.0, 1.0, 0.0), children=[
            make_node("n0", "sphere", {"radius": 0.5}, location=(0.0, -1.0, 0.0), scale=(0.3, 0.3, 0.3))])]),
    make_node("o3", "union", children=[
        make_node("n1", "ellipsoid", {"size": (1.0, 0.6, 0.4)}, scale=(0.3, 0.3, 0.3))])])


@settings(max_examples=60, deadline=None)
@given(tree=bounded_tree())
@example(tree=FRESH_CLONE_FAILURE)
def test_bounds_contain_their_subtree_and_keep_the_field(tree):
    scene = Scene(objects=(tree,))
    try:
        flat = flatten(scene)
    except SceneError as e:
        # a warp steeper than its kind's max_slope, or a frame stretched past 100:1: refused by name
        assert "\n" not in str(e) and str(e).startswith("object '")
        return
    rng = np.random.default_rng(0)
    pts = rng.uniform(-12, 12, (4000, 3))
    for fn in flat.nodes:
        if fn.bound is None or fn.is_empty:
            continue
        # the subtree's solid (field <= 0) lies inside its bound, in the frame its parent sees
        frame = np.eye(4)
        for anc in _framed_chain(flat, fn):
            frame = frame @ anc.world
        local = pts @ np.linalg.inv(frame)[:3, :3].T + np.linalg.inv(frame)[:3, 3] if fn.index else pts
        inside = reference.evaluate_node(fn, local, None, False) <= 0
        assert np.all(reference.box_distance(local[inside], fn.bound) <= 1e-6)
    with_b = reference.evaluate(flat, pts, bounds=True)
    without = reference.evaluate(flat, pts, bounds=False)
    # bounds in map() never change the solid: a subtree is skipped only where its box is farther
    # than what was already found, so where that is inside a solid the result stays inside, and
    # elsewhere the point is outside the skipped subtree's box and so outside its solid
    assert np.array_equal(with_b <= 0, without <= 0), "bounds never change the solid"
    # a skipped subtree's bound distance is at most its true distance, so where the subtree's own
    # field is no smaller than its box distance the field with bounds is never larger and near the
    # surfaces unchanged; with an UNDERESTIMATING kind in the tree (the example above) its field
    # can lie below its box distance, and the stand-in raises the field, though never above the
    # true distance
    if not any(fn.spec.name in UNDERESTIMATING for fn in flat.nodes):
        assert np.all(with_b <= without + 1e-9), "bounds never make the field larger"
        near = np.abs(without) < 0.25
        assert np.allclose(with_b[near], without[near]), "and near the surfaces they change nothing"


def _framed_chain(flat, fn):
    """The framed ancestors whose frame fn's bound is expressed in (outermost first)."""
    parents = {c.index: p for p in flat.nodes for c in p.children}
    chain, node = [], parents.get(fn.index)
    while node is not None and not node.spec.has_space:
        node = parents.get(node.index)
    while node is not None:
        if node.spec.has_space:
            chain.append(node)
            break
        node = parents.get(node.index)
    return chain[::-1] if chain else []


def test_unbounded_subtrees_say_so():
    """Planes, terrains and endless repetition have no bound, and neither has any union holding one;
    limited repetition and everything finite has one."""
    ball = make_node("ball", "sphere", {"radius": 1.0})
    cases = {
        "plane": (make_node("p", "plane"), False),
        "terrain": (make_node("t", "terrain"), False),
        "endless repeat": (make_node("r", "repeat", {"spacing": (3.0, 3.0, 0.0), "count": (0, 0, 0)},
                                     children=[ball]), False),
        "union with a plane": (make_node("u", "union", children=[ball, make_node("p2", "plane")]), False),
        "limited repeat": (make_node("l", "repeat", {"spacing": (3.0, 0.0, 0.0), "count": (4, 0, 0)},
                                     children=[ball]), True),
        "a plane cut to a box": (make_node("i", "intersection", children=[
            make_node("p3", "plane"), make_node("b", "box", {"size": (2, 2, 2)})]), True),
    }
    for name, (node, bounded) in cases.items():
        flat = flatten(Scene(objects=(node,)))
        root = next(fn for fn in flat.nodes if fn.node.name == node.name)
        assert (root.bound is not None) == bounded, name
    assert flatten(Scene(objects=(make_node("p", "plane"), ball))).bound is None
