"""Edit latency of the live preview: the many-primitive scene and the table (the measuring itself
is blender/studies/latency.py, given the scenes: it drives the interface's own code in headless Blender).

For each scene: the preset built as empties, the live preview started on its GL thread (as
Start Preview does), and once it has refined to the panel's samples, edits that move one empty
(the depsgraph handler's path: the moved object's name, then a tick), with the interface's timer
emulated at its period. Per edit it records the time from the edit to the first image that shows
it and to the full-quality one (all samples accumulated), and the CPU time the edit costs
outside GL: reading the scene on the main thread (blender/extract.py's reader) and bringing the
code and data up to date on the GL thread (core/incremental.py). Next to it, what the same edit
cost before the incremental path: reading the whole scene, flattening, generating and packing.

Times are wall-clock on this machine: on llvmpipe the frame itself dominates the latency; the
CPU time outside GL is what the reuse saves, whatever the GPU.
"""
from __future__ import annotations

import dataclasses

GRID_NAME = "grid1200"


def grid_scene(count: int = 1200):
    """`count` primitives (spheres, boxes and tori in rows, every seventh turned) under one union,
    in the Primitives preset's camera, lights and world: the many-primitive case."""
    from ..core import preset
    from ..core.scene import make_node
    kinds = [("sphere", {"radius": 0.2}), ("box", {"size": (0.2, 0.2, 0.2)}), ("torus", {})]
    side = max(1, int(round(count ** 0.5)))
    kids = [make_node(f"P{i}", kinds[i % 3][0], kinds[i % 3][1],
                      location=((i % side - side / 2) * 0.5, (i // side) * 0.5 - 2.0, 0.3),
                      rotation_euler=(0, 0, 0.3 if i % 7 == 0 else 0.0)) for i in range(count)]
    base = preset.load("primitives")
    return dataclasses.replace(base, name=f"Grid {count}", objects=(make_node("Grid", "union", {}, children=kids),))


def scenes(names, size, grid_size=None) -> list[tuple]:
    """(key, scene model, frame size) for blender/studies/latency.py's measure: each preset at `size`, the
    many-primitive scene at `grid_size` (its frames take seconds on a CPU driver; what it is
    measured for is the CPU time per edit, which the size does not change)."""
    from ..core import preset
    return [(name, grid_scene(), grid_size or size) if name == GRID_NAME else (name, preset.load(name), size)
            for name in names]


def table(rows) -> str:
    lines = ["| scene | nodes | frame | edit to first image | edit to full quality | GL frame (1 sample) / "
             "with read-back / into the image | CPU per edit outside GL: read + prepare (worst) | the same edit "
             "reading and generating everything | code generated | nodes re-packed |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['nodes']} | {r['width']}x{r['height']} | {r['first_ms_median']:.0f} ms | "
                     f"{r['full_ms_median']:.0f} ms ({r['spp']} samples) | {r['frame_ms_median']:.0f} / "
                     f"{r['call_ms_median']:.0f} / {r['show_ms_median']:.0f} ms | {r['read_ms_median']:.2f} + "
                     f"{r['prepare_ms_median']:.2f} = {r['outside_gl_ms_median']:.2f} ms "
                     f"({r['outside_gl_ms_max']:.2f}) | {r['full_rebuild_ms_median']:.0f} ms | "
                     f"{'yes' if r['code_generated'] else 'no'} | {r['nodes_repacked_max']} |")
    return "\n".join(lines)


def summary(rows, table_page, page, command: str) -> str:
    """One line for the README: the ranges over the scenes, and where the table is."""
    from .report import link

    def span(key, fmt):
        lo, hi = (f"{v:{fmt}}" for v in (min(r[key] for r in rows), max(r[key] for r in rows)))
        return lo if lo == hi else f"{lo} to {hi}"
    compiled = any(r["code_generated"] for r in rows)
    where = link(table_page, page)
    return (f"Moving one empty through the add-on's own live preview, headless on {rows[0]['device']} "
            f"({', '.join(r['scene'] for r in rows)}; the median of {rows[0]['edits']} edits each): the first "
            f"image {span('first_ms_median', '.0f')} ms after the edit, full quality ({rows[0]['spp']} samples) "
            f"{span('full_ms_median', '.0f')} ms; {span('outside_gl_ms_median', '.1f')} ms of CPU per edit outside "
            f"GL, against {span('full_rebuild_ms_median', '.0f')} ms for reading and generating everything; "
            f"{'code was generated on some edits' if compiled else 'no edit generated or compiled code'}. "
            f"Per scene: [{where}]({where}). Made by `{command}`.")
