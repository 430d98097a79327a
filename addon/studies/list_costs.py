"""The CPU an instanced frame's lists cost (issue 23, items 2 and 5): the full build of a scene's
code, data and region lists (the first frame's `prepare_cpu_ms`), and a move of one object (the next
frame's), for grids of 100 to 10,000 objects at 480x270, skipping with shadows.

    python -m addon list-costs

A move rewrites only the lists its object touches, so its CPU stays flat in the object count while
the full build grows with it."""
from __future__ import annotations

COUNTS = (100, 1000, 10000)


def measure(counts=COUNTS, size=(480, 270), moves: int = 5) -> list[dict]:
    from ..gpu.renderer import Renderer
    from ..gpu.settings import method_defaults
    from . import scaling_scenes
    rows = []
    for n in counts:
        r = Renderer()
        try:
            settings = method_defaults("skipping")
            scene = scaling_scenes.scene("grid", n)
            first = r.render(scene, settings, size=size)
            moved_ms = []
            for _ in range(moves):
                scene = scaling_scenes.moved(scene, "grid")
                moved_ms.append(r.render(scene, settings, size=size).stats.prepare_cpu_ms)
            rows.append({"objects": n, "layout": first.stats.layout, "build_cpu_ms": first.stats.prepare_cpu_ms,
                         "move_cpu_ms": sorted(moved_ms)[len(moved_ms) // 2]})
        finally:
            r.release()
    return rows


def table(rows) -> str:
    lines = ["| objects | layout | full build, CPU | one move, CPU (median) |", "|---|---|---|---|"]
    lines += [f"| {x['objects']:,} | {x['layout']} | {x['build_cpu_ms']:.0f} ms | {x['move_cpu_ms']:.1f} ms |"
              for x in rows]
    return "\n".join(lines)
