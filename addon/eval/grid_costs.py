"""What a sampled kind's grid costs (issue 26): build time and memory of a mesh node's grid at each
resolution, for the rock asset (5,120 triangles, presets/assets/rock.ply) and an 81,920-triangle sphere, by
each builder (OpenVDB's mesh to level set for the distances, or the numpy builder of core/meshsdf.py;
the six-ray winding sign and the fill beyond the band either way), with Blender's own Mesh to SDF
Grid node (4.5+) beside them where bpy has it; and a frame of each against the analytic sphere's.

    python -m addon.eval.grid_costs [--out docs/grid_costs.md]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

RESOLUTIONS = (32, 64, 96, 128, 192, 256)
NUMPY_UP_TO = 128            # the numpy builder (Blender 4.2's) is measured up to this resolution


def _meshes():
    from ..core import grids
    from .sample_assets import ASSETS, ico_sphere
    return {"rock": grids.read_mesh(ASSETS / "rock.ply"), "sphere": ico_sphere(0.5, 6)}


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
                rows.append({"mesh": name, "triangles": int(len(f)), "resolution": res, "builder": builder,
                             "nodes": list(g.shape), "MiB": g.values.nbytes / 2 ** 20, "build_ms": ms})
    return rows


def frame_costs(size=(320, 180), resolutions=(48, 96, 192)) -> list[dict]:
    """A mesh sphere's frame (skipping, warm) against the analytic sphere's, and its missed pixels."""
    from ..core.scene import Scene, make_node
    from ..gpu.renderer import Renderer
    from .metrics import missed_surface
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
    lines = ["| mesh | triangles | resolution | nodes | memory | build: OpenVDB | build: numpy | Blender's node "
             "(no read-back) |", "|---|---|---|---|---|---|---|---|"]
    seen = set()
    for x in rows:
        key = (x["mesh"], x["resolution"])
        if key in seen:
            continue
        seen.add(key)
        n = "x".join(str(v) for v in x["nodes"])
        cells = [f"{by[(*key, b)]:.0f} ms" if (*key, b) in by else "-" for b in ("openvdb", "numpy")]
        nd = f"{node[key]:.0f} ms" if key in node else "-"
        lines.append(f"| {x['mesh']} | {x['triangles']} | {x['resolution']} | {n} | {x['MiB']:.1f} MiB | "
                     f"{cells[0]} | {cells[1]} | {nd} |")
    lines += ["", "| resolution | frame: mesh / analytic sphere (llvmpipe, warm) | evaluations per pixel: mesh / "
              "sphere | surface pixels missed |", "|---|---|---|---|"]
    for x in frames:
        lines.append(f"| {x['resolution']} | {x['mesh_ms']:.0f} / {x['sphere_ms']:.0f} ms | {x['steps']:.1f} / "
                     f"{x['sphere_steps']:.1f} | {100 * x['missed']:.2f} % |")
    return "\n".join(lines)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    import importlib.util
    node_rows = []
    if importlib.util.find_spec("bpy") is not None:      # (the Blender side measures Blender's own node)
        from ..blender.grid_node import mesh_to_sdf_node_ms
        node_rows = mesh_to_sdf_node_ms(_meshes(), RESOLUTIONS)
    text = report(measure(), frame_costs(), node_rows)
    print(text)
    if a.out:
        from ..core.fileio import atomic_write_text
        atomic_write_text(a.out, f"# Sampled kinds: what a grid costs (issue 26)\n\n`python -m addon.eval.grid_costs "
                          f"--out {a.out}`, 2 CPU cores (frames on llvmpipe, 320x180). A node holds its distances as "
                          f"float32 in the atlas texture. Each build includes the six-ray winding sign and the fill "
                          f"beyond the band.\n\n{text}\n")
