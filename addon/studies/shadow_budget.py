"""Where `skipping`'s shadow-ray evaluations go, and how far the pre-pass could take them.

A full-resolution shadow ray of `skipping` is dark without an evaluation where its texel's pre-pass
shadow ray went deeper into an occluder than the two rays are apart (it passes inside it too).
Otherwise it traces its own stretch off its surface (its own surface is its own: no texel can
vouch for it), skips what its texel's ray proved clear of every occluder within reach of the
penumbra, and traces on from there unless that reached the light (shaders/start/headstart.glsl).
A ray whose texel proved nothing it can use traces all the way, as `sphere` does. This counts the
three kinds of evaluation separately (SHADOW_COUNT in shaders/lib/shadow.glsl), shadows on, one
sample per pixel:

    python -m addon shadow-budget --size 480x270 --lowres-factor 4 2 --out docs/shadow_budget.md

The last column is what this pre-pass would save if everything but the own stretches cost nothing:
if every evaluation after a skip, and every ray with nothing to skip, were free, the rays that
skip would still trace their own stretch off the surface, and the pre-pass its shadow rays. It is
2.3x on Primitives and Sponza with the pre-pass at 1/4 of the resolution, and a finer one (1/2)
shortens the own stretches by a tenth while its own shadow rays cost four times as much: the 2.5x
fewer shadow evaluations issue 13 asks for cannot come from a pre-pass that leaves each ray its
own shadow.
"""
from __future__ import annotations

from ..core.preset import PAPER_SCENES as SCENES

PARTS = ((1, "own stretch before the skip"), (2, "after the skip"), (3, "rays with nothing to skip"))


def measure(size=(480, 270), scenes=SCENES, spp: int = 1, lowres_factor: int = 4) -> list[dict]:
    from ..core import preset
    from ..gpu.renderer import Renderer
    from ..gpu.settings import ground_truth, method_defaults
    r = Renderer()
    px = size[0] * size[1]
    rows = []
    try:
        for name in scenes:
            scene = preset.load(name).with_render(shadows=True, spp=spp)
            sphere = r.render(scene, ground_truth(), size=size).stats
            skipping = method_defaults("skipping").with_(lowres_factor=lowres_factor, shadow_prepass="on")
            full = r.render(scene, skipping, size=size).stats
            row = {"scene": name, "sphere": sphere.steps.shadow / px, "skipping": full.steps.shadow / px,
                   "prepass": full.prepass_steps.shadow / px}
            for code, _ in PARTS:
                row[code] = r.render(scene, skipping.with_(shadow_count=code), size=size).stats.steps.shadow / px
            rows.append(row)
    finally:
        r.release()
    return rows


def table(rows: list[dict]) -> str:
    head = ["scene", "sphere", "skipping (full pass)", "skipping's pre-pass"] + [name for _, name in PARTS] + [
        "fewer than sphere, pre-pass included", "fewer, were only the own stretches left"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for x in rows:
        own = x[1] + x["prepass"]
        cells = [x["scene"], f"{x['sphere']:.2f}", f"{x['skipping']:.2f}", f"{x['prepass']:.2f}"]
        cells += [f"{x[code]:.2f} ({100 * x[code] / x['skipping']:.0f} %)" for code, _ in PARTS]
        cells += [f"{x['sphere'] / (x['skipping'] + x['prepass']):.2f}x", f"{x['sphere'] / own:.2f}x"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def page_body(args, size) -> str:
    """The page's text: a table per pre-pass resolution (studies/commands/common.py's page_command does
    the rest)."""
    return "shadow-ray evaluations per pixel, shadows on, 1 sample per pixel\n" + "".join(
        f"\n**Pre-pass at 1/{f} of the resolution**\n\n{table(measure(size, lowres_factor=f))}\n"
        for f in args.lowres_factor)
