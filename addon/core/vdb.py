"""OpenVDB level sets from a sampled narrow band: the grid "surface" (class level set, world-unit
distances, background = the band's half width, voxel size and origin in its transform) and the
colour grid "Cd" (vec3, invariant), as Houdini's VDB from Polygons names them and as Blender's
Volume objects load them.

OpenVDB's Python module ships inside the bpy wheel (bpy/<version>/python/lib/python3.x/
site-packages), not on sys.path: openvdb() finds it there without importing bpy.
"""
from __future__ import annotations

import glob
import importlib.util
import os
import sys
from pathlib import Path

import numpy as np

from .errors import OutputError, SDFError
from .fileio import atomic_write_bytes, one_line
from .meshing import BRICK, Band

SURFACE_GRID = "surface"
COLOUR_GRID = "Cd"


def openvdb():
    """The openvdb module: importable as is (a real Blender), or from the bpy wheel."""
    try:
        import openvdb as vdb  # noqa: F401
        return vdb
    except ImportError:
        pass
    try:                   # Blender 4.2-4.3 ship it as pyopenvdb (OpenVDB 11; renamed in 4.4)
        import pyopenvdb as vdb  # noqa: F401
        return vdb
    except ImportError:
        pass
    spec = importlib.util.find_spec("bpy")
    roots = list(spec.submodule_search_locations or []) if spec is not None else []
    for root in roots:
        for site in sorted(glob.glob(os.path.join(root, "*", "python", "lib", "python3*", "site-packages"))):
            if glob.glob(os.path.join(site, "openvdb*.so")) or glob.glob(os.path.join(site, "openvdb*.pyd")):
                if site not in sys.path:
                    sys.path.append(site)
                import openvdb as vdb
                return vdb
    raise SDFError("OpenVDB's Python module is not available: install the bpy wheel (`make venv`) "
                   "or run inside Blender")


def level_set_grids(band: Band, colours: np.ndarray | None = None):
    """(surface, Cd or None): the band's nodes with |d| < half width active; `colours` is
    (M, B, B, B, 3) linear rgb for band.values' nodes."""
    vdb = openvdb()
    g = band.grid
    bg = float(np.float32(g.band))
    h, o = g.voxel, g.origin
    matrix = [[h, 0, 0, 0], [0, h, 0, 0], [0, 0, h, 0], [float(o[0]), float(o[1]), float(o[2]), 1.0]]
    surface = vdb.FloatGrid(bg)
    surface.name = SURFACE_GRID
    surface.gridClass = vdb.GridClass.LEVEL_SET
    surface.transform = vdb.createLinearTransform(matrix)
    cd = None
    if colours is not None:
        cd = vdb.Vec3SGrid((0.0, 0.0, 0.0))
        cd.name = COLOUR_GRID
        cd.vectorType = vdb.VectorType.INVARIANT
        cd.transform = vdb.createLinearTransform(matrix)
    for m, brick in enumerate(band.bricks):
        vals = band.values[m]
        inband = np.abs(vals) < bg
        if not inband.any():
            continue
        ijk = tuple(int(v) for v in brick * BRICK)
        # outside the band: the background, which copyFromArray leaves inactive; the flood fill
        # below gives the inside ones their sign
        surface.copyFromArray(np.where(inband, vals, np.float32(bg)).astype(np.float32), ijk)
        if cd is not None:
            c = np.where(inband[..., None], colours[m], 0.0).astype(np.float32)
            cd.copyFromArray(np.ascontiguousarray(c), ijk)
    surface.signedFloodFill()
    surface.metadata = dict(surface.metadata, **{"sdf_preview:voxel_size": float(h), "sdf_preview:resolution":
                                                 int(g.resolution)})
    return surface, cd


def write_vdb(path, band: Band, colours: np.ndarray | None = None) -> Path:
    vdb = openvdb()
    grids = [gr for gr in level_set_grids(band, colours) if gr is not None]
    return atomic_write_bytes(Path(path), vdb_bytes(vdb, grids))


def vdb_bytes(vdb, grids) -> bytes:
    """The .vdb file's bytes: OpenVDB writes only to a path, so it writes to a staging file in
    memory (/dev/shm where there is one), is read back whole there (a flush that hit a full disk
    can still report success), and the bytes go to their file through atomic_write_bytes, which
    compares what lands with them. On a full output disk OpenVDB never sees a short file (its
    reader takes a cut grid header for a type name gigabytes long)."""
    import tempfile
    shm = Path("/dev/shm")
    stage_dir = shm if shm.is_dir() and os.access(shm, os.W_OK) else None
    expected = {gr.name: gr.activeVoxelCount() for gr in grids}
    with tempfile.TemporaryDirectory(prefix="sdf-vdb-", dir=stage_dir) as d:
        stage = Path(d) / "grids.vdb"
        try:
            vdb.write(str(stage), grids=grids)
            size = stage.stat().st_size
            back = vdb.readAll(str(stage))[0] if size > 0 else []
        except Exception as e:
            raise OutputError(f"cannot stage the .vdb in {d}: {one_line(e)[:200]}") from None
        if {gr.name: gr.activeVoxelCount() for gr in back} != expected:
            raise OutputError(f"cannot stage the .vdb in {d}: it reads back different from what was "
                              "written; is that disk full?")
        return stage.read_bytes()
