"""The measurements behind two choices of instanced programs, side by side in one process, warm, the
fastest of the rounds (skipping, 480x270, shadows on):

- which region lists: per tile for primary rays and per cell for the rest (`both`, the default),
  cells for everything, tiles for everything (whose shadow rays then evaluate every member);
- whether kinds of one family should share a shape: spheres, boxes and capsules are round boxes
  (a sphere of radius r is a round box of size 2r and radius r, bit for bit), so a scene of those
  kinds would loop over one shape instead of four. It was not faster (what a frame pays on llvmpipe
  is each member's reads, not the loops of the shapes), so kinds keep their shapes.

    python -m addon instanced-choices --out docs/instanced_choices.md
"""
from __future__ import annotations

import dataclasses

SIZE = (480, 270)


#: the study's kinds as the round box each is (its params -> the round box's size and radius)
ROUND_BOX_FORMS = {
    "sphere": lambda p: ((2 * p["radius"],) * 3, p["radius"]),
    "box": lambda p: (p["size"], 0.0),
    "capsule": lambda p: ((2 * p["radius"], 2 * p["radius"], max(p["height"], 2 * p["radius"])), p["radius"]),
}


def as_round_boxes(node):
    """The subtree with every sphere, box and capsule written as the round box it is."""
    kids = tuple(as_round_boxes(c) for c in node.children)
    form = ROUND_BOX_FORMS.get(node.kind)
    if form is not None:
        size, radius = form(node.param_dict)
        node = dataclasses.replace(node, kind="round_box", params=(("size", tuple(size)), ("radius", radius)))
    return dataclasses.replace(node, children=kids)


def _fastest(renderer, jobs, rounds, size):
    best = {}
    for name, scene, s in jobs:
        renderer.render(scene, s, size=size)
    for _ in range(rounds):
        for name, scene, s in jobs:
            f = renderer.render(scene, s, size=size)
            best[name] = min(best.get(name, float("inf")), f.stats.frame_ms)
    return best


def measure(size=SIZE, rounds: int = 3, cases=(("grid", 400), ("grid", 1600), ("random", 100), ("random", 1600)),
            family_cases=(("grid", 25), ("grid", 400), ("random", 25), ("random", 400))) -> dict:
    from ..gpu.renderer import Renderer
    from ..gpu.settings import method_defaults
    from . import scaling_scenes
    r = Renderer()
    out = {"lists": [], "families": [], "device": r.device}
    try:
        for layout, n in cases:
            scene = scaling_scenes.scene(layout, n)
            jobs = [(lists, scene, method_defaults("skipping").with_(layout="instanced", lists=lists))
                    for lists in ("both", "cells", "tiles")]
            out["lists"].append({"layout": layout, "n": n, **_fastest(r, jobs, rounds, size)})
        for layout, n in family_cases:
            scene = scaling_scenes.scene(layout, n)
            rb = dataclasses.replace(scene, objects=tuple(as_round_boxes(o) for o in scene.objects))
            s = method_defaults("skipping").with_(layout="instanced")
            out["families"].append({"layout": layout, "n": n,
                                    **_fastest(r, [("kinds", scene, s), ("round boxes", rb, s)], rounds, size)})
    finally:
        r.release()
    return out


def table(m: dict) -> str:
    from .report import markdown_table
    a = markdown_table(["layout", "objects", "both (tiles for primary rays, cells for the rest)", "cells only",
                        "tiles only"],
                       [[x["layout"], x["n"], f"{x['both']:.0f} ms", f"{x['cells']:.0f} ms", f"{x['tiles']:.0f} ms"]
                        for x in m["lists"]])
    b = markdown_table(["layout", "objects", "every kind its own shape", "spheres, boxes, capsules as round boxes"],
                       [[x["layout"], x["n"], f"{x['kinds']:.0f} ms", f"{x['round boxes']:.0f} ms"]
                        for x in m["families"]])
    return f"{m['device']}:\n\n**Which lists**\n\n{a}\n\n**Kinds of one family in one shape**\n\n{b}\n"


def page_body(args, size) -> str:
    """The page's text (studies/commands/common.py's page_command does the rest)."""
    return table(measure(size))
