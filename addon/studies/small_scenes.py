"""Small scenes where a fixed cost is most of the frame: is `skipping` still faster than `sphere`?

Two scenes: a sphere and a box alone under a sun, and the camera inside a hollow box with four
balls and two point lights. Each with shadows on and off, side by side in one process, warm, the
fastest of the rounds: `sphere`, `relaxed`, `skipping` with its pre-pass's shadow rays on and
off, and `skipping` without its pre-pass. What it showed decided `shadow_prepass=auto`: on
llvmpipe the pre-pass's shadow rays made `skipping` slower than `sphere` with shadows on both,
and without them it is faster.

    python -m addon small-scenes --size 480x270 --out docs/small_scenes.md
"""
from __future__ import annotations

from ..core.scene import Camera, Light, RenderSettings, Scene, make_node


def two_primitives(size=(480, 270)) -> Scene:
    return Scene(name="a sphere and a box under a sun", camera=Camera(location=(0, -6, 2), rotation_euler=(1.3, 0, 0),
                                                                       lens=35),
                 lights=(Light(type="SUN", rotation_euler=(0.6, 0.2, 0.5), angle=0.05),),
                 render=RenderSettings(resolution=size, shadows=True),
                 objects=(make_node("ball", "sphere", {"radius": 0.6}, location=(-0.8, 0, 0.6)),
                          make_node("cube", "box", {"size": (1, 1, 1)}, location=(0.9, 0.3, 0.5))))


def hollow_room(size=(480, 270)) -> Scene:
    shell = make_node("room", "onion", {"thickness": 0.2},
                      children=[make_node("box", "box", {"size": (8, 8, 4)}, location=(0, 0, 2))])
    balls = [make_node(f"ball{i}", "sphere", {"radius": 0.4}, location=(x, y, 0.4))
             for i, (x, y) in enumerate([(-1, 1), (1, 2), (0, -1), (2, -2)])]
    lights = (Light(type="POINT", name="Left", location=(-2, 0, 3.5), energy=200, radius=0.2),
              Light(type="POINT", name="Right", location=(2, 1, 3.5), energy=200, radius=0.3))
    return Scene(name="inside a hollow box, two point lights",
                 camera=Camera(location=(0, -3.5, 1.5), rotation_euler=(1.4, 0, 0), lens=24),
                 lights=lights, render=RenderSettings(resolution=size, shadows=True), objects=(shell, *balls))


def configs():
    from ..gpu.settings import method_defaults
    return [("sphere", method_defaults("sphere")), ("relaxed", method_defaults("relaxed")),
            ("skipping, shadow pre-pass on", method_defaults("skipping").with_(shadow_prepass="on")),
            ("skipping, shadow pre-pass off", method_defaults("skipping").with_(shadow_prepass="off")),
            ("skipping without its pre-pass", method_defaults("skipping").with_(prepass=False))]


def measure(size=(480, 270), rounds: int = 7) -> list[dict]:
    from ..gpu.renderer import Renderer
    r = Renderer()
    rows = []
    try:
        for scene in (two_primitives(size), hollow_room(size)):
            for shadows in (True, False):
                sc = scene.with_render(shadows=shadows)
                cfg = configs()
                for _, s in cfg:                      # compile, and build the driver's variants, untimed
                    r.render(sc, s, size=size)
                    r.render(sc, s, size=size)
                best = {name: None for name, _ in cfg}
                for _ in range(rounds):
                    for name, s in cfg:
                        f = r.render(sc, s, size=size)
                        if best[name] is None or f.stats.frame_ms < best[name].frame_ms:
                            best[name] = f.stats
                for name, _ in cfg:
                    st = best[name]
                    rows.append({"scene": scene.name, "shadows": shadows, "config": name, "frame_ms": st.frame_ms,
                                 "steps_per_pixel": st.steps_per_pixel, "pass_ms": st.pass_ms, "device": st.device})
    finally:
        r.release()
    return rows


def table(rows: list[dict]) -> str:
    from .report import markdown_table
    out = []
    for scene in dict.fromkeys(r["scene"] for r in rows):
        for shadows in (True, False):
            sel = [r for r in rows if r["scene"] == scene and r["shadows"] == shadows]
            sphere = next(r for r in sel if r["config"] == "sphere")["frame_ms"]
            body = [[r["config"], f"{r['frame_ms']:.2f}", f"{sphere / r['frame_ms']:.2f}x", f"{r['steps_per_pixel']:.1f}",
                     ", ".join(f"{k} {v:.2f}" for k, v in r["pass_ms"].items())] for r in sel]
            out.append(f"**{scene}, shadows {'on' if shadows else 'off'}**\n\n"
                       + markdown_table(["configuration", "ms", "against sphere", "evaluations / px", "passes (ms)"], body))
    return "\n\n".join(out)


def page_body(args, size) -> str:
    """The page's text (studies/commands/common.py's page_command does the rest)."""
    rows = measure(size)
    return f"{rows[0]['device']}, warm frames, the fastest of 7 rounds:\n\n{table(rows)}\n"
