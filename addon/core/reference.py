"""The numpy evaluator of a whole scene: the same field as the generated GLSL, in float64.

It mirrors codegen's emission node for node (frames, distance factors, the pre-pass
inflation), so it is the oracle for GLSL tests, bounds tests and the CPU-side checks
(is the camera inside a solid?).
"""
from __future__ import annotations

import numpy as np

from .catalog import COMBINE, DOMAIN, MODIFIER, PRIMITIVE
from .flatten import FlatNode, FlatScene, flatten
from .kinds.operators import op_warp_bound
from .mathutil import transform_points
from .scene import Scene

EMPTY = 1e30


def evaluate(scene_or_flat: Scene | FlatScene, points, inflation: dict[int, float] | None = None) -> np.ndarray:
    """Distances at (N, 3) world points; `inflation` maps node index -> pre-pass scale s."""
    flat = scene_or_flat if isinstance(scene_or_flat, FlatScene) else flatten(scene_or_flat)
    p = np.atleast_2d(np.asarray(points, dtype=np.float64))
    live = flat.live_roots
    if not live:
        return np.full(len(p), EMPTY)
    return _union([evaluate_node(r, p, inflation) for r in live])


def _union(ds):
    out = ds[0]
    for d in ds[1:]:
        out = np.minimum(out, d)
    return out


def evaluate_node(fn: FlatNode, p: np.ndarray, inflation: dict[int, float] | None = None) -> np.ndarray:
    a = fn.node.param_dict
    cat = fn.category
    live = fn.live_children
    if cat == PRIMITIVE:
        q = transform_points(fn.inv_composite, p)
        s = (inflation or {}).get(fn.index, 1.0)
        if s != 1.0:
            return fn.spec.reference(q / s, **a) * (fn.dist_factor * s)
        return fn.spec.reference(q, **a) * fn.dist_factor
    if cat == COMBINE:
        ds = [evaluate_node(c, p, inflation) for c in live]
        out = ds[0]
        for d in ds[1:]:
            out = fn.spec.reference(out, d, **a)
        return out
    if cat == DOMAIN:
        local = transform_points(fn.inv_composite, p)
        q = fn.spec.reference(local, **a)
        d = _union([evaluate_node(c, q, inflation) for c in live]) * fn.dist_factor
        if fn.warp_values is not None:
            d = op_warp_bound(d, local[:, list(fn.spec.warp_axes)], fn.warp_values)
        return d
    if cat == MODIFIER:
        if fn.spec.has_space:
            q = transform_points(fn.inv_composite, p)
            d = _union([evaluate_node(c, q, inflation) for c in live])
            return fn.spec.reference(d, q, **a) * fn.dist_factor
        return fn.spec.reference(_union([evaluate_node(c, p, inflation) for c in live]), **a)
    raise AssertionError(cat)


def primitive_values(flat: FlatScene, point) -> dict[int, float]:
    """Each primitive's own field at one world point, seen through its ancestors' frames and
    folds (is the camera inside it?): node index -> value."""
    p = np.atleast_2d(np.asarray(point, dtype=np.float64))
    out: dict[int, float] = {}

    def visit(fn: FlatNode, q: np.ndarray):
        if fn.category == PRIMITIVE:
            local = transform_points(fn.inv_composite, q)
            out[fn.index] = float(fn.spec.reference(local, **fn.node.param_dict)[0])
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
