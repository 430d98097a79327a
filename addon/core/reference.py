"""The numpy evaluator of a whole scene: the same field as the generated GLSL, in float64.

It mirrors codegen's emission node for node (frames, distance factors, the pre-pass
inflation), so it is the oracle for GLSL tests, bounds tests and the CPU-side checks
(is the camera inside a solid?).
"""
from __future__ import annotations

import numpy as np

from . import shapes
from .catalog import COMBINE, DOMAIN, MEMBERS, MODIFIER, PRIMITIVE
from .bounds import union_bounds
from .constants import FAR
from .flatten import FlatNode, FlatScene, UnionPlan, flatten
from .kinds.operators import op_warp_bound
from .mathutil import transform_points
from .scene import Scene


def evaluate(scene_or_flat: Scene | FlatScene, points, inflation: dict[int, float] | None = None,
             bounds: bool = False) -> np.ndarray:
    """Distances at (N, 3) world points; `inflation` maps node index -> pre-pass scale s;
    `bounds` skips subtrees by their bounding volumes exactly as the generated map() does."""
    flat = scene_or_flat if isinstance(scene_or_flat, FlatScene) else flatten(scene_or_flat)
    p = np.atleast_2d(np.asarray(points, dtype=np.float64))
    live = flat.live_roots
    if not live:
        return np.full(len(p), FAR)
    return _union_like(flat.root_plan, p, inflation, bounds)


def _union(ds):
    out = ds[0]
    for d in ds[1:]:
        out = np.minimum(out, d)
    return out


def box_distance(p: np.ndarray, bound) -> np.ndarray:
    lo, hi = bound
    c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    q = np.abs(p - c) - h
    return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)


def _union_like(plan: UnionPlan, p: np.ndarray, inflation, bounds: bool) -> np.ndarray:
    """A union's plan (flatten's plan_bounds) as codegen emits it: the groups (laid out as loops, in
    clusters) first, then the rest, with bounds each `bound_tested` one behind its bound's test."""
    if not bounds:        # each group's loop keeps its own running minimum, as the GLSL does
        parts = [_groups_union([g], p, inflation, bounds, np.full(len(p), np.inf)) for g in plan.groups]
        return _union(parts + [evaluate_node(c, p, inflation, bounds) for c in plan.rest])
    acc = _groups_union(plan.groups, p, inflation, bounds, np.full(len(p), np.inf))
    for k in plan.rest:
        d = evaluate_node(k, p, inflation, bounds)
        if not k.bound_tested:
            acc = np.minimum(acc, d)
            continue
        bd = box_distance(p, k.bound)
        acc = np.minimum(acc, np.where(bd < acc, d, bd))
    return acc


def _groups_union(groups, p, inflation, bounds, acc):
    """The loops over same-kind primitives: large ones over bounded clusters (always, as in GLSL)."""
    for g in groups:
        if g.clusters == 1:              # small groups: a plain loop, member tests only with bounds
            for m in g.members:
                d = evaluate_node(m, p, inflation, bounds)
                test = box_distance(p, m.bound) < acc if (bounds and m.bound is not None) else True
                acc = np.where(test, np.minimum(acc, d), acc)
            continue
        for c in range(g.clusters):
            cluster = g.members[c * g.cluster_size:(c + 1) * g.cluster_size]
            cb = union_bounds([m.bound for m in cluster])
            open_ = box_distance(p, cb) < acc if cb is not None else np.ones(len(p), bool)
            for m in cluster:
                test = open_ & (box_distance(p, m.bound) < acc if m.bound is not None else True)
                acc = np.where(test, np.minimum(acc, evaluate_node(m, p, inflation, bounds)), acc)
    return acc


def evaluate_node(fn: FlatNode, p: np.ndarray, inflation: dict[int, float] | None = None,
                  bounds: bool = False) -> np.ndarray:
    a = fn.param_values
    cat = fn.category
    if cat == PRIMITIVE:
        q = transform_points(fn.inv_composite, p)
        s = (inflation or {}).get(fn.index, 1.0)
        if s != 1.0:
            return fn.spec.reference(q / s, **a) * (fn.dist_factor * s)
        return fn.spec.reference(q, **a) * fn.dist_factor
    if cat == COMBINE:
        if fn.spec.plain_union:
            return _union_like(fn.union_plan, p, inflation, bounds)
        # the canonical order (core/shapes.py), as codegen and the instanced program fold
        first, ordered = shapes.fold_operands(fn)
        if first is None and fn.spec.operands != MEMBERS:
            first, ordered = ordered[0], ordered[1:]
        if bounds and fn.spec.cuts and len(ordered) > 0:
            out = evaluate_node(first, p, inflation, bounds)
            for c in ordered:         # a smooth cut reaches its blend beyond the cutter (as codegen)
                cut = fn.spec.reference(out, evaluate_node(c, p, inflation, bounds), **a)
                out = np.where(box_distance(p, c.bound) - fn.blend < -out, cut, out) if c.bound_tested else cut
            return out
        if fn.spec.operands == MEMBERS:
            out = np.full(len(p), FAR)             # as the generated fold starts (exact: FAR is far)
        else:
            out = evaluate_node(first, p, inflation, bounds)
        for c in ordered:
            out = fn.spec.reference(out, evaluate_node(c, p, inflation, bounds), **a)
        return out
    if cat == DOMAIN:
        local = transform_points(fn.inv_composite, p)
        if any(fn.reach):
            d = _repeat_with_reach(fn, local, a, inflation, bounds) * fn.dist_factor
        else:
            q = fn.spec.reference(local, **a)
            d = _union_like(fn.union_plan, q, inflation, bounds) * fn.dist_factor
        if fn.warp_values is not None:
            d = op_warp_bound(d, local[:, list(fn.spec.warp_axes)], fn.warp_values)
        return d
    if cat == MODIFIER:
        if fn.spec.has_space:
            q = transform_points(fn.inv_composite, p)
            d = _union_like(fn.union_plan, q, inflation, bounds)
            return fn.spec.reference(d, q, **a) * fn.dist_factor
        return fn.spec.reference(_union_like(fn.union_plan, p, inflation, bounds), **a)
    raise AssertionError(cat)


def _repeat_with_reach(fn: FlatNode, local: np.ndarray, a: dict, inflation, bounds: bool = False) -> np.ndarray:
    from .kinds.operators import op_repeat_cell
    kx, ky, kz = fn.reach
    best = np.full(len(local), np.inf)
    for ox in range(-kx, kx + 1):
        for oy in range(-ky, ky + 1):
            for oz in range(-kz, kz + 1):
                q = op_repeat_cell(local, a["spacing"], a["count"], (ox, oy, oz))
                best = np.minimum(best, _union_like(fn.union_plan, q, inflation, bounds))
    beyond = np.full(len(local), fn.cell_bound)
    if fn.local_bound is not None:
        beyond = np.maximum(beyond, box_distance(local, fn.local_bound))
    return np.minimum(best, beyond)


def primitive_values(flat: FlatScene, point) -> dict[int, float]:
    """Each primitive's own field at one world point, seen through its ancestors' frames and
    folds (is the camera inside it?): node index -> value."""
    p = np.atleast_2d(np.asarray(point, dtype=np.float64))
    out: dict[int, float] = {}

    def visit(fn: FlatNode, q: np.ndarray):
        if fn.category == PRIMITIVE:
            local = transform_points(fn.inv_composite, q)
            out[fn.index] = float(fn.spec.reference(local, **fn.param_values)[0])
            return
        if fn.category == DOMAIN:
            q = fn.spec.reference(transform_points(fn.inv_composite, q), **fn.node.param_dict)
        elif fn.spec.has_space:
            q = transform_points(fn.inv_composite, q)
        for c in fn.live_children:
            visit(c, q)

    for r in flat.live_roots:
        visit(r, p)
    return out


def trace_rays(flat: FlatScene, ro: np.ndarray, rd: np.ndarray, tmin: np.ndarray, tmax: np.ndarray,
               rel_eps: float = 1e-7, max_steps: int = 20000) -> np.ndarray:
    """Float64 sphere tracing of many rays to a tight relative threshold: the first surface
    each ray meets (from inside a solid: the inner surface), inf where none."""
    t = np.array(tmin, dtype=np.float64)
    tmax = np.asarray(tmax, dtype=np.float64)
    side = np.sign(evaluate(flat, ro + t[:, None] * rd))
    side[side == 0] = 1.0
    out = np.full(len(t), np.inf)
    active = np.ones(len(t), dtype=bool)
    for _ in range(max_steps):
        if not active.any():
            break
        idx = np.nonzero(active)[0]
        d = side[idx] * evaluate(flat, ro[idx] + t[idx, None] * rd[idx])
        hit = d < rel_eps * np.maximum(t[idx], 1.0)
        out[idx[hit]] = t[idx[hit]]
        t[idx] += np.where(hit, 0.0, np.maximum(d, 0.0))
        gone = t[idx] > tmax[idx]
        active[idx[hit | gone]] = False
    return out
