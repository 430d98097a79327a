"""What a sampled kind's grid costs (issue 26): build time and memory of a mesh node's grid at each
resolution, for the rock asset (5,120 triangles, presets/assets/rock.ply) and an 81,920-triangle sphere, by
each builder (OpenVDB's mesh to level set for the distances, or the numpy builder of core/meshsdf.py;
the six-ray winding sign and the fill beyond the band either way), with Blender's own Mesh to SDF
Grid node beside them where bpy has it; and a frame of each against the analytic sphere's.

    python -m addon bench --grids --out docs/grid_costs.md   (make bench runs it)
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

RESOLUTIONS = (32, 64, 96, 128, 192, 256)
NUMPY_UP_TO = 128            # the numpy builder (Blender 4.2's) is measured up to this resolution


def _meshes():
    from ..core.meshfile import read_mesh
    from .sample_assets import ASSETS, ico_sphere
    return {"rock": read_mesh(ASSETS / "rock.ply"), "sphere": ico_sphere(0.5, 6)}


def measure(resolutions=RESOLUTIONS, numpy_up_to=NUMPY_UP_TO) -> list[dict]:
    from ..core import grids
    builders = ["openvdb", "numpy"] if grids.openvdb_available() else ["numpy"]
    rows = []
    for name, (v, f) in _meshes().items():
        for res in resolutions:
            for builder in builders:
                if builder == "numpy" and res > numpy_up_to:
                    continue
                t0 = time.perf_counter()
                g = grids.from_mesh(v, f, res, builder=builder)
                ms = (time.perf_counter() - t0) * 1e3
                row = {"mesh": name, "triangles": int(len(f)), "resolution": res, "builder": builder,
                       "nodes": list(g.shape), "MiB": g.values.nbytes / 2 ** 20, "build_ms": ms}
                if builder == "openvdb":         # its distances alone, as Blender's node makes them
                    t0 = time.perf_counter()
                    grids.openvdb_unsigned(v, f, g.origin, g.voxel, g.shape, g.band / g.voxel)
                    row["distances_ms"] = (time.perf_counter() - t0) * 1e3
                rows.append(row)
    return rows


def frame_costs(size=(320, 180), resolutions=(48, 96, 192)) -> list[dict]:
    """A mesh sphere's frame (skipping, warm) against the analytic sphere's, and its missed pixels."""
    from ..core.scene import Scene, make_node
    from ..gpu.renderer import Renderer
    from ..eval.metrics import missed_surface
    from .sample_assets import ico_sphere, write_ply
    import tempfile
    rows = []
    r = Renderer()
    try:
        with tempfile.TemporaryDirectory() as d:
            ply = write_ply(Path(d) / "ball.ply", *ico_sphere(0.8, 5))
            ground = make_node("ground", "plane")
            ball = Scene(objects=(make_node("ball", "sphere", {"radius": 0.8}, location=(0, 0, 1)), ground))

            def warm(sc):
                r.render(sc, size=size)
                t0 = time.perf_counter()
                f = r.render(sc, size=size)
                return f, (time.perf_counter() - t0) * 1e3
            ref, ref_ms = warm(ball)
            for res in resolutions:
                mesh = Scene(objects=(make_node("rock", "mesh", {"file": str(ply), "resolution": res},
                                                location=(0, 0, 1)), ground))
                f, ms = warm(mesh)
                rows.append({"resolution": res, "mesh_ms": ms, "sphere_ms": ref_ms,
                             "steps": f.stats.steps_per_pixel, "sphere_steps": ref.stats.steps_per_pixel,
                             "missed": float(missed_surface(ref.depth, f.depth).mean())})
    finally:
        r.release()
    return rows


def report(rows, frames, node_rows=()) -> str:
    node = {(x["mesh"], x["resolution"]): x["ms"] for x in node_rows}
    by = {(x["mesh"], x["resolution"], x["builder"]): x["build_ms"] for x in rows}
    dist = {(x["mesh"], x["resolution"]): x["distances_ms"] for x in rows if "distances_ms" in x}
    lines = ["| mesh | triangles | resolution | nodes | memory | build: OpenVDB | of which its distances | "
             "build: numpy | Blender's node (distances, no read-back) |", "|---|---|---|---|---|---|---|---|---|"]
    seen = set()
    for x in rows:
        key = (x["mesh"], x["resolution"])
        if key in seen:
            continue
        seen.add(key)
        n = "x".join(str(v) for v in x["nodes"])
        cells = [f"{by[(*key, b)]:.0f} ms" if (*key, b) in by else "-" for b in ("openvdb", "numpy")]
        nd = f"{node[key]:.0f} ms" if key in node else "-"
        dd = f"{dist[key]:.0f} ms" if key in dist else "-"
        lines.append(f"| {x['mesh']} | {x['triangles']} | {x['resolution']} | {n} | {x['MiB']:.1f} MiB | "
                     f"{cells[0]} | {dd} | {cells[1]} | {nd} |")
    lines += ["", "| resolution | frame: mesh / analytic sphere (llvmpipe, warm) | evaluations per pixel: mesh / "
              "sphere | surface pixels missed |", "|---|---|---|---|"]
    for x in frames:
        lines.append(f"| {x['resolution']} | {x['mesh_ms']:.0f} / {x['sphere_ms']:.0f} ms | {x['steps']:.1f} / "
                     f"{x['sphere_steps']:.1f} | {100 * x['missed']:.2f} % |")
    return "\n".join(lines)


def run(out: Path, command: str, blender_node=None) -> str:
    """Measure everything, in one process, and write the page `out` and results.json beside it;
    `blender_node(meshes, resolutions)` times Blender's own node (the command line passes
    blender/studies/grid_node.py's where bpy is: eval never imports Blender)."""
    import json

    from ..core.fileio import atomic_write_text
    node_rows = blender_node(_meshes(), RESOLUTIONS) if blender_node is not None else []
    rows, frames = measure(), frame_costs()
    text = report(rows, frames, node_rows)
    atomic_write_text(out.with_name(out.stem + "_results.json"),
                      json.dumps({"command": command, "builds": rows, "frames": frames, "blender_node": node_rows},
                                 indent=1) + "\n")
    atomic_write_text(out, f"# Sampled kinds: what a grid costs (issue 26)\n\n`{command}`, 2 CPU cores (frames on "
                      f"llvmpipe, 320x180). A node holds its distances as float32 in the atlas texture. Each build "
                      f"includes the six-ray winding sign and the fill beyond the band.\n\n{NOTES}\n\n{text}\n")
    print(text)
    return text


NOTES = ("The builder is chosen from these: OpenVDB's mesh to level set gives the distances where its Python "
         "module is (Blender itself, the bpy 4.5+ wheels), the numpy builder (core/meshsdf.py) where it is not "
         "(the bpy 4.2 wheel); both take the sign from the six-ray winding vote, and every grid is filled beyond "
         "its band (a SciPy distance transform where SciPy is). Blender's own Mesh to SDF Grid node makes the "
         "distances alone at about the speed of OpenVDB's module (the same library), but its grid cannot be read "
         "back as numpy without sampling it (0.5-1.4 s for 64-128 voxels in issue 26's measurement) and its sign "
         "is the flood fill that one hole defeats, so it is not used.")
