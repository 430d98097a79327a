"""One `NodeKind` drives everything: what a kind does is declared in its definition (catalog fields
such as `operands`, `plain_union`, `extra_texels`, `cell_reach`), never inferred from its name.

The source check: every module under addon/ except the catalog and its kinds is parsed, and a
comparison (==, !=, in, not in) fails it when one side is a registered kind name (a string, or a
tuple, list or set holding one) and another side names a node kind, which is either of
  - an expression that mentions `kind` or `spec` (a variable or an attribute: `kind`, `n.kind`,
    `fn.spec.name`, `spec.name`), whatever the name, or
  - an attribute `.name` (`k.name` for a kind from catalog.kinds()), for kind names that are not
    also tracing-method names: "sphere" is a method too, and `method.name == "sphere"` is no kind.
Scenes built from kind names (make_node("g", "repeat", ...)) compare nothing and are not caught.
"""
from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from addon.core import catalog, codegen, reference
from addon.core.flatten import BOUND_TEXELS, flatten, pack_nodes
from addon.core.scene import Scene, make_node
from addon.gpu import methods
from addon.gpu.settings import BENCH_ONLY_METHODS, METHODS

ROOT = Path(__file__).resolve().parents[2] / "addon"
EXEMPT = (ROOT / "core" / "catalog.py", ROOT / "core" / "kinds")
_COMPARE_OPS = (ast.Eq, ast.NotEq, ast.In, ast.NotIn)


def _strings(node: ast.AST) -> set[str]:
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return {node.value}
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return {e.value for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)}
    return set()


def _names_a_kind(node: ast.AST) -> str:
    """"strong" where the expression mentions kind or spec, "name" for an attribute .name, else ""."""
    for sub in ast.walk(node):
        if isinstance(sub, ast.Name) and sub.id in ("kind", "spec"):
            return "strong"
        if isinstance(sub, ast.Attribute) and sub.attr in ("kind", "spec"):
            return "strong"
    return "name" if isinstance(node, ast.Attribute) and node.attr == "name" else ""


def kind_name_comparisons(source: str, kinds: set[str], methods_: set[str]) -> list[tuple[int, str]]:
    """(line, comparison) for each comparison of a kind name, by the rule in the docstring."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Compare) or not all(isinstance(op, _COMPARE_OPS) for op in node.ops):
            continue
        sides = [node.left, *node.comparators]
        named = set().union(*(_strings(s) for s in sides)) & kinds
        if not named:
            continue
        evidence = {_names_a_kind(s) for s in sides if not _strings(s)}
        if "strong" in evidence or ("name" in evidence and named - methods_):
            out.append((node.lineno, ast.unparse(node)))
    return out


def _modules():
    for path in sorted(ROOT.rglob("*.py")):
        if path == EXEMPT[0] or EXEMPT[1] in path.parents:
            continue
        yield path


def test_no_kind_name_is_compared_outside_the_catalog():
    kinds = set(catalog.names())
    found = [f"{path.relative_to(ROOT.parent)}:{line}: {text}" for path in _modules()
             for line, text in kind_name_comparisons(path.read_text(), kinds, set(METHODS + BENCH_ONLY_METHODS))]
    assert not found, "declare a capability on NodeKind instead of comparing kind names:\n" + "\n".join(found)


@pytest.mark.parametrize("code", [
    'fn.spec.name == "union"',
    'fn.spec.name in ("subtraction", "smooth_subtraction")',
    '"subtraction" in spec.name',
    'n.kind != "plane"',
    'kind == "intersection"',
    'k.name in ("plane", "terrain")',
    'self.spec.name == "repeat"',
    'spec.name == "sphere"',
])
def test_the_check_catches_the_comparisons_it_replaced(code):
    assert kind_name_comparisons(code, set(catalog.names()), set(METHODS)), code


@pytest.mark.parametrize("code", [
    's.method == "sphere"',                 # a tracing method, not a kind
    'method.name == "sphere"',
    'r["label"] != "sphere"',
    'fn.spec.operands == "members"',       # a capability value, not a kind name
    'kind in ("if", "ifdef")',             # the shader preprocessor's directive kinds
])
def test_the_check_passes_what_names_no_kind(code):
    assert not kind_name_comparisons(code, set(catalog.names()), set(METHODS)), code


# ---- the capabilities drive the behaviour: a kind with another name behaves the same ----------

def _spheres(n, radius=0.2):
    return [make_node(f"s{i}", "sphere", {"radius": radius}, location=(0.5 * (i % 5) - 1, 0.5 * (i // 5), 1))
            for i in range(n)]


def _scenes(kind):
    """Scenes that exercise what the kind's capabilities change (loops, bounds, cutters, texels)."""
    if kind in ("union", "smooth_union"):
        kids = _spheres(20)
    elif kind in ("subtraction", "smooth_subtraction"):
        kids = [make_node("body", "box", {"size": (3, 3, 1)}, location=(0, 1, 1)), *_spheres(18, 0.3)]
    elif kind == "repeat":      # content wider than its cell: neighbouring cells are evaluated
        kids = [make_node("bar", "box", {"size": (1.6, 0.2, 0.2)}, rotation_euler=(0, 0, 0.4))]
    else:
        kids = [make_node("bar", "box", {"size": (0.6, 0.6, 2.0)})]
    params = {"spacing": (1.0, 1.0, 0.0)} if kind == "repeat" else {"rate": 2.0} if kind == "twist" else {}
    return Scene(objects=(make_node("op", kind, params, children=kids), make_node("ground", "plane")))


@pytest.mark.parametrize("kind", ["union", "smooth_union", "subtraction", "smooth_subtraction", "repeat", "twist"])
def test_a_kind_under_another_name_is_flattened_generated_and_evaluated_the_same(kind, monkeypatch):
    clone = dataclasses.replace(catalog.get(kind), name=f"{kind}_again")
    monkeypatch.setitem(catalog._KINDS, clone.name, clone)
    scene = _scenes(kind)
    op = scene.objects[0]
    again = dataclasses.replace(scene, objects=(dataclasses.replace(op, kind=clone.name), *scene.objects[1:]))
    a, b = flatten(scene), flatten(again)
    assert [fn.texel_count for fn in a.nodes] == [fn.texel_count for fn in b.nodes]
    assert a.groups.keys() == b.groups.keys()
    assert np.array_equal(pack_nodes(a), pack_nodes(b))
    ga, gb = codegen.generate(scene, bounds=True), codegen.generate(again, bounds=True)
    assert ga.functions == gb.functions and ga.cull.signature() == gb.cull.signature()
    pts = np.random.default_rng(0).uniform((-3, -2, -1), (3, 4, 3), (2000, 3))
    for bounds in (False, True):
        assert np.array_equal(reference.evaluate(a, pts, bounds=bounds), reference.evaluate(b, pts, bounds=bounds))
    parity = [(fn.index, sub) for fn, sub in methods._primitives_with_parity(a)]
    assert parity == [(fn.index, sub) for fn, sub in methods._primitives_with_parity(b)]


def test_cutters_are_the_subtracted_operands():
    flat = flatten(_scenes("subtraction"))
    parity = {fn.node.name: sub for fn, sub in methods._primitives_with_parity(flat)}
    assert parity.pop("body") is False and parity.pop("ground") is False
    assert parity and all(parity.values())
    assert {k.name for k in catalog.kinds() if k.cuts} == {"subtraction", "smooth_subtraction"}


def test_only_the_plain_union_loops_over_its_primitives():
    assert flatten(_scenes("union")).groups
    assert not flatten(_scenes("smooth_union")).groups        # blended pairwise, in order


@pytest.mark.parametrize("kind", ["repeat", "twist"])
def test_the_extra_texels_hold_the_derived_data_up_to_the_bound(kind):
    """The derived data (a warp's cylinder; a repetition's cell bound and reach, then the bound of
    its cells beyond) fills the block from extra_texel to the node's own bound."""
    fn = flatten(_scenes(kind)).nodes[0]
    used = 1 if fn.spec.warp else 1 + BOUND_TEXELS
    assert fn.spec.extra_texels == used and fn.extra_texel + used == fn.bound_texel
    if kind == "repeat":
        assert any(fn.reach) and fn.cell_bound < 1.0


@pytest.mark.parametrize("kind", [k.name for k in catalog.kinds(catalog.PRIMITIVE) if k.invariant_axes])
def test_a_solid_is_the_same_moved_along_its_invariant_axes(kind):
    pts = np.random.default_rng(1).uniform(-3, 3, (500, 3))
    here = reference.evaluate(Scene(objects=(make_node("a", kind),)), pts)
    for axis in catalog.get(kind).invariant_axes:
        moved = make_node("a", kind, location=tuple(0.37 if i == axis else 0.0 for i in range(3)))
        assert np.allclose(reference.evaluate(Scene(objects=(moved,)), pts), here, atol=1e-12)
    across = make_node("a", kind, location=tuple(0.0 if i in catalog.get(kind).invariant_axes else 0.37
                                                 for i in range(3)))
    assert not np.allclose(reference.evaluate(Scene(objects=(across,)), pts), here)
