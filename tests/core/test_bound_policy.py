"""The bound policy is decided once, in flatten (plan_bounds): which subtrees map() with bounds tests
before it evaluates them, and how far a blend widens a cutter's bound. The generated GLSL and the
numpy reference both read that one decision, so they cannot disagree (issue 27, item 5)."""
from __future__ import annotations

import re

import numpy as np
import pytest

from addon.core import codegen, instanced, reference
from addon.core.flatten import LOOP_MIN, flatten, pack_nodes
from addon.core.scene import Scene, make_node


def _scene() -> Scene:
    """Every place a bound is tested, or not: a union's operands (with a loop of same-kind spheres
    before them, and without), a repetition's and a rounding's operands, a smooth cut's bounded and
    unbounded cutters, an unbounded plane among the roots."""
    spheres = [make_node(f"s{i}", "sphere", {"radius": 0.2}, location=(0.5 * i, 3.0, 0.0)) for i in range(LOOP_MIN)]
    looped = make_node("looped", "union", children=[*spheres, make_node("lone_box", "box", {"size": (0.4, 0.4, 0.4)},
                                                                          location=(0.0, 4.0, 0.0)),
                                                     make_node("lone_torus", "torus", location=(2.0, 4.0, 0.0))])
    cut = make_node("cut", "smooth_subtraction", {"k": 0.3}, children=[
        make_node("block", "box", {"size": (2.0, 2.0, 2.0)}),
        make_node("hole", "sphere", {"radius": 0.6}, location=(1.0, 0.0, 0.0)),
        make_node("slab", "plane", location=(0.0, 0.0, -0.8)),
        make_node("notch", "cylinder", location=(-1.0, 1.0, 0.0))])
    rounded = make_node("rounded", "round", {"radius": 0.1}, location=(-4.0, 0.0, 0.0), children=[
        make_node("r_box", "box"), make_node("r_ball", "sphere", {"radius": 0.4}, location=(0.0, 1.5, 0.0))])
    rows = make_node("rows", "repeat", {"spacing": (1.5, 0.0, 0.0), "count": (3, 0, 0)}, location=(0.0, -4.0, 0.0),
                     children=[make_node("cap", "capsule"), make_node("cone", "cone", location=(0.0, 0.0, 1.0))])
    blob = make_node("blob", "smooth_union", {"k": 0.4}, location=(4.0, 0.0, 0.0),
                     children=[make_node("b1", "sphere"), make_node("b2", "box", location=(0.6, 0.0, 0.0))])
    return Scene(objects=(make_node("floor", "plane", location=(0.0, 0.0, -3.0)), looped, cut, rounded, rows, blob))


def _codegen_tested(flat) -> set[str]:
    """The nodes whose own bound texels the bounded map() tests (outside the loops' computed reads)."""
    src, _ = codegen.generate_function(flat, "map", bounds=True)
    by_texel = {fn.bound_texel: fn.node.name for fn in flat.nodes}
    return {by_texel[int(t)] for t in re.findall(r"boundDistanceRows\(\w+, N(\d+), N\d+\)", src) if int(t) in by_texel}


def _reference_tested(flat, monkeypatch) -> set[str]:
    """The nodes whose bounds the reference with bounds measures, outside the loops' members."""
    by_box = {id(fn.bound[0]): fn.node.name for fn in flat.nodes if fn.bound is not None and fn.cluster is None}
    seen: set[str] = set()
    measure = reference.box_distance

    def spy(p, bound):
        if id(bound[0]) in by_box:
            seen.add(by_box[id(bound[0])])
        return measure(p, bound)

    monkeypatch.setattr(reference, "box_distance", spy)
    pts = np.random.default_rng(3).uniform(-6.0, 6.0, (400, 3))
    reference.evaluate(flat, pts, bounds=True)
    monkeypatch.setattr(reference, "box_distance", measure)
    return seen


def test_codegen_and_the_reference_test_the_subtrees_flatten_decided(monkeypatch):
    flat = flatten(_scene())
    decided = {fn.node.name for fn in flat.nodes if fn.bound_tested}
    # the policy itself: a loop's union tests what follows it, another union what follows its first
    # operand; a cut its bounded cutters; nothing unbounded and no loop's member on its own
    assert {"lone_box", "lone_torus", "hole", "notch", "r_ball", "cone", "looped"} <= decided
    assert not decided & {"floor", "slab", "block", "r_box", "cap", "b1", "b2"}
    assert not decided & {f"s{i}" for i in range(LOOP_MIN)}
    assert _codegen_tested(flat) == decided == _reference_tested(flat, monkeypatch)
    # both read the decision rather than working it out again: turned off, neither tests it
    for name in ("lone_box", "hole", "cone"):
        next(fn for fn in flat.nodes if fn.node.name == name).bound_tested = False
    assert _codegen_tested(flat) == decided - {"lone_box", "hole", "cone"} == _reference_tested(flat, monkeypatch)


def test_an_instanced_layout_decides_no_bound_tests():
    flat = flatten(_scene(), instanced=True)
    assert not any(fn.bound_tested for fn in flat.nodes) and flat.groups == {}
    assert [fn.node.name for fn in flat.root_plan.rest] == [r.node.name for r in flat.live_roots]


@pytest.mark.parametrize("kind", ["smooth_union", "smooth_subtraction", "union", "subtraction"])
def test_a_blend_widens_by_its_kinds_bound_grow_in_both(kind):
    params = {"k": 0.35} if kind.startswith("smooth") else {}
    scene = Scene(objects=(make_node("op", kind, params, children=[
        make_node("a", "box", {"size": (2.0, 2.0, 2.0)}), make_node("b", "sphere", {"radius": 0.5},
                                                                    location=(1.2, 0.0, 0.0))]),))
    flat = flatten(scene)
    op = flat.roots[0]
    grow = op.spec.bound_grow(op.param_values) if op.spec.bound_grow is not None else 0.0
    assert op.blend == grow == (op.param_values["k"] if params else 0.0)   # (the blend radius, as validated)
    # the written program reads it from the operator's bound texel (w), packed from the same field
    assert pack_nodes(flat)[op.bound_texel, 3] == np.float32(grow)
    src, _ = codegen.generate_function(flat, "map", bounds=True)
    if op.spec.cuts:
        widened = re.search(rf"boundDistanceRows\(\w+, N\d+, N\d+\)( - N{op.bound_texel}\.w)? < -", src)
        assert widened is not None and bool(widened.group(1)) == (grow > 0)
    # the instanced program's tile and cell lists widen its members' boxes by it too (a plain union's
    # operands are the root's members there, which blend with nothing)
    blends = {(c.owner.node.name if c.owner is not None else None): c.blend
              for c in instanced.generate(scene).layout.contexts}
    assert blends.get("op", blends[None]) == grow


def test_the_reference_widens_a_smooth_cut_as_far_as_it_blends():
    """Points inside the minuend just beyond the cutter's box, within the blend: a cut test that did
    not widen by the blend would skip the cutter there, and the field would change."""
    k = 0.4
    scene = Scene(objects=(make_node("cut", "smooth_subtraction", {"k": k}, children=[
        make_node("block", "box", {"size": (3.0, 3.0, 3.0)}),
        make_node("hole", "sphere", {"radius": 0.5}, location=(0.0, 0.0, 1.5))]),))
    flat = flatten(scene)
    hole = flat.roots[0].children[1]
    assert hole.bound_tested
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1.0, 1.0, (4000, 3)) * [1.0, 1.0, 0.05] + [0.0, 0.0, 0.85]   # just below the hole's box
    assert np.all(reference.box_distance(pts, hole.bound) > 0)
    with_b, without = reference.evaluate(flat, pts, bounds=True), reference.evaluate(flat, pts)
    assert np.array_equal(with_b, without)
    flat.roots[0].blend = 0.0                       # the widening dropped: the field changes
    assert not np.array_equal(reference.evaluate(flat, pts, bounds=True), without)
