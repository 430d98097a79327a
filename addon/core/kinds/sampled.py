"""Sampled kinds (issue 26): an OpenVDB level set (`vdb`) and a triangle mesh (`mesh`, from a PLY or
OBJ file) as SDF primitives, each a narrow-band distance grid the shader samples from the scene's
grid atlas (core/grids.py, shaders/lib/grids.glsl). Their field is a bound everywhere, Lipschitz
sqrt(3) (the trilinear interpolant of 1-Lipschitz samples), so they take that step factor."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import grids
from ..catalog import PRIMITIVE, NodeKind, Param, register

# the defaults: a pebble 1 m across, as a mesh and as a level set (python -m addon sample-assets)
ASSETS = Path(__file__).resolve().parents[3] / "presets" / "assets"

DERIVED = (Param("grid_origin", "vec3", (0.0, 0.0, 0.0), description="the grid's first node"),
           Param("grid_nodes", "vec3", (2.0, 2.0, 2.0), description="nodes along each axis"),
           Param("grid_atlas", "vec3", (0.0, 0.0, 0.0), description="the grid's first texel in the atlas"),
           Param("grid_voxel", "float", 1.0, description="the distance between nodes"))
GLSL = "sdGrid({p}, {grid_origin}, {grid_nodes}, {grid_atlas}, {grid_voxel})"


def _box(g) -> tuple:
    return (np.asarray(g.lo, dtype=np.float64), np.asarray(g.hi, dtype=np.float64))


def _tightness(g) -> float:
    """field / distance at least: inside the box the band's half width over itself and two voxels
    (beyond the band a node holds its distance less a voxel: grids.beyond_the_band), outside it a
    third (max(a, s - a) against s + a, where a is the way to the box and s the sample there)."""
    return min(g.band / (g.band + 2.0 * g.voxel), 1.0 / 3.0)


def _sampled(name, label, description, params, grid_of, takes_mesh_object=False):
    return register(NodeKind(
        name=name, category=PRIMITIVE, label=label, description=description, params=tuple(params),
        glsl=GLSL, exact=False, lib="lib/grids.glsl",
        weakness="a sampled grid: trilinear between nodes (within half a voxel of the distance over the band, "
                 "steeper than 1 by up to sqrt(3)), saturating at the band's half width, a bound outside its box",
        reference=lambda p, **a: grid_of(a, a.get("grid_reach", 0.0)).sample(p),
        aabb=lambda a: _box(grid_of(a, a.get("grid_reach", 0.0))), lipschitz=lambda a, _aabb=None: math.sqrt(3.0),
        tightness=lambda a, _aabb=None: _tightness(grid_of(a, a.get("grid_reach", 0.0))),
        display=("CUBE", lambda a: 0.5 * float(np.max(grid_of(a).hi - grid_of(a).lo))),
        grid=grid_of, derived=DERIVED, takes_mesh_object=takes_mesh_object))


_sampled("vdb", "OpenVDB Level Set", "A float level set from a .vdb file (a bake, Blender's volumes, any OpenVDB "
         "tool), in the node's frame.",
         [Param("file", "str", str(ASSETS / "pebble.vdb"), unit="path", description="the .vdb file"),
          Param("grid", "str", "surface", description="the level set's grid name")],
         lambda a, reach=0.0: grids.vdb_grid(a["file"], a["grid"]))

_sampled("mesh", "Mesh", "A triangle mesh from a PLY or OBJ file as a narrow-band distance grid, in the node's "
         "frame. Its inside is where most of six axis rays from a point leave the mesh a net number of times, so "
         "small holes and self-intersections keep it; an open mesh (a sheet, which encloses nothing) is a shell "
         "'Shell' thick.",
         [Param("file", "str", str(ASSETS / "pebble.ply"), unit="path", description="the .ply or .obj file"),
          Param("resolution", "int", 96, 8, 256, "", "voxels along the mesh's longest side", packed=False),
          Param("shell", "float", 0.0, 0.0, 1e3, "m", "an open mesh's thickness (0: two voxels)", packed=False)],
         lambda a, reach=0.0: grids.mesh_grid(a["file"], a["resolution"], reach, a.get("shell", 0.0)),
         takes_mesh_object=True)
