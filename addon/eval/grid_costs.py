"""What a sampled kind's grid costs (issue 26): build time and memory of a mesh node's grid at each
resolution, for the rock asset (5,120 triangles, presets/assets/rock.ply) and an 81,920-triangle sphere, built by
OpenVDB's mesh to level set and filled beyond the band; and a frame of each against the analytic
sphere's.

    python -m addon.eval.grid_costs [--out docs/grid_costs.md]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

RESOLUTIONS = (32, 64, 96, 128, 192, 256)


def measure(resolutions=RESOLUTIONS) -> list[dict]:
    from ..core import grids
    from .sample_assets import ASSETS, ico_sphere
    meshes = {"rock": grids.read_mesh(ASSETS / "rock.ply"), "sphere": ico_sphere(0.5, 6)}
    rows = []
    for name, (v, f) in meshes.items():
        for res in resolutions:
            t0 = time.perf_counter()
            g = grids.from_mesh(v, f, res)
            ms = (time.perf_counter() - t0) * 1e3
            rows.append({"mesh": name, "triangles": int(len(f)), "resolution": res, "nodes": list(g.shape),
                         "MiB": g.values.nbytes / 2 ** 20, "build_ms": ms})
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


def report(rows, frames) -> str:
    lines = ["| mesh | triangles | resolution | nodes | memory | build |", "|---|---|---|---|---|---|"]
    for x in rows:
        n = "x".join(str(v) for v in x["nodes"])
        lines.append(f"| {x['mesh']} | {x['triangles']} | {x['resolution']} | {n} | {x['MiB']:.1f} MiB | "
                     f"{x['build_ms']:.0f} ms |")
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
    text = report(measure(), frame_costs())
    print(text)
    if a.out:
        from ..core.fileio import atomic_write_text
        atomic_write_text(a.out, f"# Sampled kinds: what a grid costs (issue 26)\n\n`python -m addon.eval.grid_costs "
                          f"--out {a.out}`, 2 CPU cores (OpenVDB's mesh to level set; frames on llvmpipe, 320x180). "
                          f"A node holds its distances as float32 in the atlas texture.\n\n{text}\n")
