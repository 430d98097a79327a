"""Shapes and contexts: what of a subtree the generated code depends on, and the order operands fold in.

A *context* is the set of operands an operator folds: the root (the implicit union of the
scene), a union, a smooth union, a subtraction's cutters, an intersection's operands, and the
operands a domain operator or a modifier unions before it acts. Two folds:

- MIN: the operands' union (the root, unions, domain and modifier operands). It is order-free,
  so a plain union among its operands is not an operand of its own: its operands join it
  (flattened), which is exact (min is associative).
- FOLD: the kind's pairwise template, left to right (smooth union, subtraction, intersection and
  their smooth forms). Smooth templates are not associative, so the order is part of the field.

The order operands fold in is *canonical*: grouped by their shape's signature (sorted), then
in the order they are listed. Reordering operands of different shapes changes nothing, and the
written program (codegen) and the instanced one (core/instanced.py), which loops over the
operands of one shape at a time, fold in the same order, so they give the same field.

A *shape* is a subtree's structure as an instanced program sees it: a primitive's kind, or an
operator's kind with the shape of its first operand (subtraction kinds) and the set of shapes
of its context's members. Counts, transforms, parameters and materials are data.
"""
from __future__ import annotations

from dataclasses import dataclass

from .catalog import COMBINE, CUTTERS, MEMBERS, PRIMITIVE

MIN = "min"
FOLD = "fold"


@dataclass
class Context:
    """The operands one operator (or the root, owner None) folds."""
    owner: object | None            # FlatNode, or None for the root
    fold: str                       # MIN or FOLD
    first: object | None            # the minuend of a cut, folded onto before the members
    members: list                   # FlatNodes, flattened (MIN) and live, in the order they are listed
    identity: str = "far"           # where the fold starts when it has no first: "far" (unions), "-far" (intersections)


def fold_of(fn) -> str:
    """MIN for the operands of unions, domain operators and modifiers; FOLD for the other combinations."""
    if fn.category == COMBINE and not fn.spec.plain_union:
        return FOLD
    return MIN


def is_plain_union(fn) -> bool:
    return fn.category == COMBINE and fn.spec.plain_union


def _flattened(kids: list) -> list:
    """A MIN context's members: plain unions among them give their own live operands instead."""
    out = []
    stack = list(reversed(kids))
    while stack:
        k = stack.pop()
        if is_plain_union(k):
            stack.extend(reversed(k.live_children))
        else:
            out.append(k)
    return out


def context(fn) -> Context | None:
    """The context of an operator (None for a primitive)."""
    if fn.category == PRIMITIVE:
        return None
    live = fn.live_children
    if fold_of(fn) == MIN:
        return Context(fn, MIN, None, _flattened(live))
    if fn.spec.operands == CUTTERS:
        return Context(fn, FOLD, live[0] if live else None, live[1:])
    return Context(fn, FOLD, None, list(live), "far" if fn.spec.operands == MEMBERS else "-far")


def root_context(flat) -> Context:
    return Context(None, MIN, None, _flattened(flat.live_roots))


def signature(fn) -> str:
    """A live node's shape signature, computed bottom-up over its subtree once and kept on the
    node (`FlatNode.shape_signature`; a refresh keeps the structure, so it stays right)."""
    s = fn.shape_signature
    if s:
        return s
    for node in _post_order(fn):            # iterative: deep trees stay off Python's stack
        if node.shape_signature:
            continue
        ctx = context(node)
        if ctx is None:
            node.shape_signature = node.spec.name
            continue
        members = ",".join(sorted({m.shape_signature for m in ctx.members}))
        first = f"{ctx.first.shape_signature}|" if ctx.first is not None else ""
        node.shape_signature = f"{node.spec.name}({first}{members})"
    return fn.shape_signature


def _post_order(root):
    out, stack = [], [(root, False)]
    while stack:
        fn, done = stack.pop()
        if done:
            out.append(fn)
            continue
        stack.append((fn, True))
        for c in reversed(fn.live_children):
            stack.append((c, False))
    return out


def canonical(members: list) -> list:
    """Members in canonical order: by shape signature, then as listed (a stable sort)."""
    return sorted(members, key=signature)


def fold_operands(fn) -> tuple[object | None, list]:
    """A FOLD combination's (first, others) as written code folds them: the minuend of a cut and its
    cutters in canonical order; otherwise no first and every operand in canonical order."""
    live = fn.live_children
    if fn.spec.operands == CUTTERS:
        return (live[0] if live else None), canonical(live[1:])
    return None, canonical(live)
