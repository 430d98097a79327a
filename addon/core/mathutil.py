"""Small 3D math on numpy arrays: Blender's Euler XYZ, TRS matrices, decomposition."""
from __future__ import annotations

import math

import numpy as np


def euler_xyz_matrix(rx: float, ry: float, rz: float) -> np.ndarray:
    """3x3 rotation for Blender's 'XYZ' Euler mode: X applied first, then Y, then Z."""
    cx, sx = math.cos(rx), math.sin(rx)
    cy, sy = math.cos(ry), math.sin(ry)
    cz, sz = math.cos(rz), math.sin(rz)
    rot_x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]], dtype=np.float64)
    rot_y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]], dtype=np.float64)
    rot_z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]], dtype=np.float64)
    return rot_z @ rot_y @ rot_x


def matrix_to_euler_xyz(rot: np.ndarray) -> tuple[float, float, float]:
    """Inverse of euler_xyz_matrix for a pure rotation (the same branch Blender picks)."""
    r = np.asarray(rot, dtype=np.float64)
    cy = math.hypot(r[0, 0], r[1, 0])
    if cy > 16 * np.finfo(np.float32).eps:
        rx = math.atan2(r[2, 1], r[2, 2])
        ry = math.atan2(-r[2, 0], cy)
        rz = math.atan2(r[1, 0], r[0, 0])
    else:  # gimbal lock: put everything into X
        rx = math.atan2(-r[1, 2], r[1, 1])
        ry = math.atan2(-r[2, 0], cy)
        rz = 0.0
    return rx, ry, rz


def trs_matrix(location, rotation_euler, scale) -> np.ndarray:
    """4x4 affine matrix T @ R @ S, as Blender composes an object's local transform."""
    m = np.eye(4, dtype=np.float64)
    m[:3, :3] = euler_xyz_matrix(*rotation_euler) @ np.diag(np.asarray(scale, dtype=np.float64))
    m[:3, 3] = np.asarray(location, dtype=np.float64)
    return m


def decompose_trs(m: np.ndarray) -> tuple[tuple, tuple, tuple]:
    """Split an affine matrix without shear into location, Euler XYZ and scale."""
    m = np.asarray(m, dtype=np.float64)
    loc = m[:3, 3].copy()
    basis = m[:3, :3]
    scale = np.linalg.norm(basis, axis=0)
    if np.linalg.det(basis) < 0:
        scale[0] = -scale[0]
    safe = np.where(np.abs(scale) > 0, scale, 1.0)
    rot = basis / safe
    return tuple(map(float, loc)), matrix_to_euler_xyz(rot), tuple(map(float, scale))


def affine_inverse(m: np.ndarray) -> np.ndarray:
    """Inverse of a 4x4 affine matrix; singular (zero-scale) matrices give a pseudo-inverse.

    The 3x3 part is inverted from its cofactors in plain floats: LAPACK's inverse of a matrix this
    small costs more in call overhead (and, with OpenBLAS's threads on a busy machine, in waiting)
    than the arithmetic, and flattening inverts two matrices per node."""
    m = np.asarray(m, dtype=np.float64)
    (a, b, c), (d, e, f), (g, h, i) = m[:3, :3].tolist()
    c0, c1, c2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * c0 + b * c1 + c * c2
    inv = np.eye(4, dtype=np.float64)
    if abs(det) > 1e-300 and math.isfinite(det):
        r = 1.0 / det
        inv_basis = np.array([[c0 * r, (c * h - b * i) * r, (b * f - c * e) * r],
                              [c1 * r, (a * i - c * g) * r, (c * d - a * f) * r],
                              [c2 * r, (b * g - a * h) * r, (a * e - b * d) * r]])
    else:
        inv_basis = np.linalg.pinv(m[:3, :3])
    inv[:3, :3] = inv_basis
    inv[:3, 3] = -inv_basis @ m[:3, 3]
    return inv


def singular_values(m: np.ndarray) -> tuple[float, float]:
    """(smallest, largest) singular value of the linear part."""
    s = np.linalg.svd(np.asarray(m, dtype=np.float64)[:3, :3], compute_uv=False)
    return float(s[-1]), float(s[0])


def min_singular_value(m: np.ndarray) -> float:
    """Smallest singular value of the linear part: the factor that keeps a local distance a bound."""
    return float(np.linalg.svd(np.asarray(m, dtype=np.float64)[:3, :3], compute_uv=False)[-1])


def max_singular_value(m: np.ndarray) -> float:
    return float(np.linalg.svd(np.asarray(m, dtype=np.float64)[:3, :3], compute_uv=False)[0])


def transform_points(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Apply a 4x4 affine matrix to (N, 3) points."""
    m = np.asarray(m, dtype=np.float64)
    return p @ m[:3, :3].T + m[:3, 3]


def normalize(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def distance_transform(outside: np.ndarray) -> np.ndarray:
    """For each True cell of a 3D mask, a lower bound on the Euclidean distance (in cells) to the
    nearest False cell; 0 on False cells. SciPy's exact transform where SciPy is installed; else
    (Blender's Python has numpy only) the city-block distance over sqrt(3), which is never more
    than the Euclidean one, by two sweeps per axis of numpy slices."""
    try:
        from scipy.ndimage import distance_transform_edt
    except ImportError:
        pass
    else:
        return distance_transform_edt(outside)
    big = float(sum(outside.shape)) + 1.0
    d = np.where(outside, big, 0.0)
    for axis in range(d.ndim):
        a = np.moveaxis(d, axis, 0)              # a view: the sweeps write through it
        for i in range(1, a.shape[0]):
            np.minimum(a[i], a[i - 1] + 1.0, out=a[i])
        for i in range(a.shape[0] - 2, -1, -1):
            np.minimum(a[i], a[i + 1] + 1.0, out=a[i])
    return d / math.sqrt(3.0)
