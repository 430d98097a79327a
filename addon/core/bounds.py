"""Axis-aligned bounding boxes as numpy (lo, hi) pairs; None stands for unbounded."""
from __future__ import annotations

import itertools

import numpy as np

from .mathutil import transform_points

Aabb = tuple[np.ndarray, np.ndarray]


def transform_aabb(m: np.ndarray, box: Aabb | None) -> Aabb | None:
    if box is None:
        return None
    lo, hi = box
    corners = np.array(list(itertools.product(*zip(lo, hi))), dtype=np.float64)
    pts = transform_points(m, corners)
    return pts.min(axis=0), pts.max(axis=0)


def union_bounds(boxes) -> Aabb | None:
    boxes = list(boxes)
    if not boxes or any(b is None for b in boxes):
        return None
    return (np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0))


def intersect_bounds(boxes) -> Aabb | None:
    finite = [b for b in boxes if b is not None]
    if not finite:
        return None
    lo = np.max([b[0] for b in finite], axis=0)
    hi = np.min([b[1] for b in finite], axis=0)
    return lo, np.maximum(hi, lo)


def expand(box: Aabb | None, r) -> Aabb | None:
    if box is None:
        return None
    r = np.asarray(r, dtype=np.float64)
    return box[0] - r, box[1] + r
