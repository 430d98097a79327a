"""The sampled kinds' default files (presets/assets): a pebble as a binary PLY mesh and as an
OpenVDB level set, so that a new Mesh or OpenVDB node shows something, and every kind's defaults
render in the tests.

    python -m addon sample-assets
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

ASSETS = Path(__file__).resolve().parents[2] / "presets" / "assets"


def ico_sphere(radius: float = 0.5, subdivisions: int = 3):
    """A closed triangle mesh of a sphere: an icosahedron, subdivided and pushed out."""
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
         (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11),
         (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, float) / np.linalg.norm(p) for p in v]
    for _ in range(subdivisions):
        mid, nf = {}, []

        def m(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                p = verts[a] + verts[b]
                verts.append(p / np.linalg.norm(p))
                mid[key] = len(verts) - 1
            return mid[key]
        for a, b, c in f:
            ab, bc, ca = m(a, b), m(b, c), m(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    return np.array(verts) * radius, np.array(f, dtype=np.int64)


def write_ply(path: Path, v: np.ndarray, f: np.ndarray) -> Path:
    from ..core.meshfile import write_mesh_ply
    return write_mesh_ply(path, v, f)


def rock(radius: float = 0.6, subdivisions: int = 4):
    """A lumpy stone: an ico sphere pushed in and out by a few waves (deterministic)."""
    v, f = ico_sphere(1.0, subdivisions)
    bump = (0.12 * np.sin(3.1 * v[:, 0] + 1.3) * np.cos(2.3 * v[:, 1] - 0.4) + 0.08 * np.sin(5.7 * v[:, 2] + 2.1)
            + 0.05 * np.cos(7.9 * v[:, 0] * v[:, 1] + 0.7))
    return v * (radius * (1.0 + bump))[:, None] * (1.0, 0.85, 0.7), f


def make(folder: Path = ASSETS) -> list[Path]:
    from ..core import grids
    from ..core.vdb import openvdb
    folder.mkdir(parents=True, exist_ok=True)
    v, f = ico_sphere()
    ply = write_ply(folder / "pebble.ply", v, f)
    write_ply(folder / "rock.ply", *rock())
    vdb = openvdb()
    g = vdb.FloatGrid.createLevelSetFromPolygons(v.astype(np.float32), triangles=f.astype(np.uint32),
                                                   transform=vdb.createLinearTransform(1.0 / 32), halfWidth=3.0)
    g.name = "surface"
    out = folder / "pebble.vdb"
    vdb.write(str(out), grids=[g])
    grids.read_level_set(out)                  # it reads back
    return [ply, out, folder / "rock.ply"]
