"""The numerical stress suite: where sphere tracing breaks, every method must stay correct.

Each case is a scene built to provoke one pitfall (far away, tiny, grazing, inside, badly
scaled, deep, many, crossing repetition, extreme blends, overshoot, zero size, range
ends, steep warps). Every method renders it; against `sphere` on the same frame the case
reports NaN/Inf pixels, rays that ended at the step limit, the most evaluations any pixel
took, the depth error and the missed-surface pixels, and whether it passed.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..core import catalog
from ..core.fileio import atomic_write_text
from ..core.scene import Camera, Light, Material, RenderSettings, Scene, World, make_node
from ..eval import metrics
from ..gpu import methods
from ..gpu.renderer import Renderer
from ..gpu.settings import ground_truth
from .report import markdown_table

# every method a user may choose, and the shipped one with culling
STRESS_METHODS = (*methods.offered(), f"{methods.DEFAULT}:cull=true")


def method_settings(label: str):
    from .bench import parse_config
    return parse_config(label).settings
SIZE = (128, 72)


@dataclass
class Case:
    name: str
    description: str
    build: Callable[[], Scene]
    max_missed_fraction: float = 0.002       # against sphere, on the same frame
    max_step_limit_fraction: float = 0.005
    min_hit_fraction: float = 0.01           # the case must show something
    extra: dict = field(default_factory=dict)


def _sun():
    return (Light(type="SUN", rotation_euler=(0.6, 0.2, 0.4), energy=3.0, angle=0.05),)


def case_scene(objects, camera=None, lights=None, **render) -> Scene:
    return Scene(name="stress", camera=camera or Camera(location=(0, -6, 1.5), rotation_euler=(1.35, 0, 0)),
                 lights=_sun() if lights is None else lights, world=World(color=(0.3, 0.4, 0.5)),
                 render=RenderSettings(resolution=SIZE, **render), objects=tuple(objects))


def far_content():
    cam = Camera(location=(0, 0, 0), rotation_euler=(math.pi / 2, 0, 0), lens=50, clip_start=1.0, clip_end=2e5)
    objs = [make_node("far ball", "sphere", {"radius": 800.0}, location=(-1500, 5e4, 0)),
            make_node("farther box", "box", {"size": (3000, 3000, 3000)}, location=(2500, 9e4, 0)),
            make_node("far torus", "torus", {"major_radius": 1500, "minor_radius": 400}, location=(0, 2e4, -1500),
                      rotation_euler=(1.2, 0, 0))]
    return case_scene(objs, cam)


def tiny_features():
    cam = Camera(location=(0, -0.01, 0), rotation_euler=(math.pi / 2, 0, 0), lens=50, clip_start=1e-5, clip_end=1.0)
    objs = [make_node("grain", "sphere", {"radius": 1e-4}, location=(0, 0.002, 0)),
            make_node("hair", "box_frame", {"size": (1e-3, 1e-3, 1e-3), "thickness": 1e-4}, location=(0.0004, 0.003, 0)),
            make_node("flake", "cylinder", {"radius": 2e-4, "height": 1e-4}, location=(-0.0004, 0.0025, 0.0002),
                      rotation_euler=(0.5, 0.2, 0))]
    return case_scene(objs, cam, shadows=False)


def tiny_shadowed():
    """tiny_features with a sun's shadows on (issue 24, item 8)."""
    return tiny_features().with_render(shadows=True)


def grazing_plane():
    cam = Camera(location=(0, 0, 0.02), rotation_euler=(math.radians(89.5), 0, 0.0), lens=35, clip_end=500.0)
    objs = [make_node("ground", "plane", material=Material(checker_size=0.5)),
            make_node("post", "cylinder", {"radius": 0.05, "height": 0.4}, location=(0.2, 3.0, 0.2))]
    return case_scene(objs, cam)


def inside_solid():
    cam = Camera(location=(0, 0, 0), rotation_euler=(1.4, 0, 0.3))
    objs = [make_node("solid", "sphere", {"radius": 5.0}),
            make_node("inner box", "box", {"size": (1, 1, 1)}, location=(0, 2, 0))]
    return case_scene(objs, cam)


def inside_hollow():
    cam = Camera(location=(0, 0, 0), rotation_euler=(1.4, 0, 0.3))
    room = make_node("room", "onion", {"thickness": 0.3}, children=[make_node("shell", "box", {"size": (8, 8, 5)})])
    objs = [room, make_node("statue", "octahedron", {"radius": 0.5}, location=(0.5, 2.5, -0.5))]
    lights = (Light(type="POINT", location=(0, 0, 2), energy=800.0, radius=0.1),)
    return case_scene(objs, cam, lights)


def nonuniform_scale():
    objs = [make_node("blade", "box", {"size": (1, 1, 1)}, location=(0, 0, 1), rotation_euler=(0.3, 0.2, 0.4),
                      scale=(3.0, 0.003, 1.0)),
            # (a sphere scaled unevenly is traced as an ellipsoid, refused beyond 100:1: flatten.MAX_SCALE_RATIO)
            make_node("needle", "sphere", {"radius": 1.0}, location=(1, 1, 1), scale=(0.02, 2.0, 0.02)),
            make_node("ground", "plane", scale=(1000.0, 1.0, 1.0))]
    return case_scene(objs)


def deep_tree(depth: int = 72):
    def box(i):
        return make_node(f"p{i}", "box", {"size": (0.2, 0.2, 0.2)},
                         location=(0.4 * math.cos(i), 0.4 * math.sin(i), 1 + 0.01 * i))

    def ball(i):            # an intersection's partner holds the whole tree, which it keeps
        return make_node(f"p{i}", "sphere", {"radius": 50.0})

    levels = (("union", {}, box), ("smooth_union", {"k": 0.05}, box), ("intersection", {}, ball))
    node = make_node("leaf", "sphere", {"radius": 0.3}, location=(0, 0, 1))
    for i in range(depth):
        kind, params, partner = levels[i % 3]
        node = make_node(f"op{i}", kind, params, children=[node, partner(i)])
    return case_scene([node])


def many_primitives(n: int = 1200):
    rng = np.random.default_rng(0)
    kinds = ("sphere", "box", "torus", "capsule")
    objs = [make_node(f"n{i}", kinds[i % 4], location=tuple(rng.uniform(-4, 4, 3) + (0, 4, 0)),
                      rotation_euler=tuple(rng.uniform(-1, 1, 3)), scale=(0.15, 0.15, 0.15)) for i in range(n)]
    return case_scene(objs)


def ten_thousand():
    # 10,000 primitives of four kinds on a ground plane under a sun: no method, and not the reference,
    # may run into llvmpipe's loop cap (an instanced program with its lists: the auto layout)
    from .scaling_scenes import grid
    sc = grid(10000)
    return case_scene(sc.objects, sc.camera, sc.lights)


def repetition_crossing():
    # the content (1.6 wide) is wider than its cell (1.0): neighbouring cells must be seen
    rep = make_node("grid", "repeat", {"spacing": (1.0, 1.0, 0.0), "count": (0, 0, 0)}, children=[
        make_node("bar", "box", {"size": (1.6, 0.2, 0.2)}, rotation_euler=(0, 0, 0.4)),
        make_node("ball", "sphere", {"radius": 0.45}, location=(0.45, 0.3, 0.2))])
    return case_scene([rep], Camera(location=(0.3, -5, 3), rotation_euler=(0.9, 0, 0.2)))


def smooth_extremes():
    a = make_node("tiny k", "smooth_union", {"k": 1e-6}, location=(-1.2, 0, 1), children=[
        make_node("a1", "sphere", {"radius": 0.5}), make_node("a2", "box", {"size": (0.8, 0.8, 0.8)}, location=(0.5, 0, 0))])
    b = make_node("huge k", "smooth_union", {"k": 100.0}, location=(1.2, 0, 1), children=[
        make_node("b1", "sphere", {"radius": 0.5}), make_node("b2", "sphere", {"radius": 0.3}, location=(0.5, 0, 0.3))])
    c = make_node("huge cut", "smooth_subtraction", {"k": 50.0}, location=(0, 2, 1), children=[
        make_node("c1", "box", {"size": (1, 1, 1)}), make_node("c2", "sphere", {"radius": 0.4})])
    return case_scene([a, b, c])


def overshoot():
    # thin plates behind one another at a grazing angle: over-relaxed steps must not skip them
    plates = [make_node(f"plate{i}", "box", {"size": (4.0, 0.004, 3.0)}, location=(0, 1.0 + 0.25 * i, 1),
                        rotation_euler=(0, 0, 1.35)) for i in range(6)]
    return case_scene(plates + [make_node("ground", "plane")], Camera(location=(-3, -4, 1.2), rotation_euler=(1.5, 0, -0.9)))


def zero_size():
    objs = [make_node("point", "sphere", {"radius": 0.0}, location=(0, 0, 1)),
            make_node("flat", "box", {"size": (0.0, 0.0, 0.0)}, location=(1, 0, 1)),
            make_node("no torus", "torus", {"major_radius": 0.0, "minor_radius": 0.0}, location=(-1, 0, 1)),
            make_node("null scale", "box", location=(0, 1, 1), scale=(0.0, 1.0, 1.0)),
            make_node("ground", "plane")]
    return case_scene(objs)


def parameter_extremes():
    objs = [make_node("ground", "plane")]
    for i, k in enumerate(catalog.kinds(catalog.PRIMITIVE)):
        if k.aabb(k.defaults()) is None:
            continue                # unbounded (ground plane, terrain): the scene's ground stands for them
        for j, end in enumerate(("min", "max")):
            params = {}
            for p in k.params:
                lo = p.min if p.min is not None else p.default
                hi = p.max if p.max is not None else p.default
                v = lo if end == "min" else hi
                if p.is_vector:
                    v = tuple(v for _ in range(3)) if not isinstance(p.default[0], bool) else p.default
                params[p.name] = v if not isinstance(p.default, bool) else p.default
            # range ends are huge (1e4 m): scale each node down so they stay in the frame
            objs.append(make_node(f"{k.name}_{end}", k.name, params, location=(i * 0.6 - 6, 4 + 3 * j, 1),
                                  scale=(1e-4,) * 3 if end == "max" else (1, 1, 1)))
    return case_scene(objs, Camera(location=(0, -8, 4), rotation_euler=(1.2, 0, 0), lens=20))


def steep_warps():
    tw = make_node("twisted", "twist", {"rate": 6.0}, location=(-1, 0, 1), children=[
        make_node("t bar", "box", {"size": (0.6, 0.6, 2.0)})])
    bd = make_node("bent", "bend", {"rate": 2.5}, location=(1, 0, 1), children=[
        make_node("b bar", "box", {"size": (2.0, 0.3, 0.3)})])
    fl = make_node("fluted", "flutes", {"count": 64, "depth": 0.1, "radius": 0.4}, location=(0, 1.5, 1), children=[
        make_node("column", "cylinder", {"radius": 0.4, "height": 2})])
    tr = make_node("terrain", "terrain", {"amplitude": 3.0, "frequency": 0.5, "octaves": 6, "seed": 3},
                   location=(0, 0, -3))
    return case_scene([tw, bd, fl, tr])


def warps_at_limit():
    """Issue 24, item 8: a twist and a bend at rate 15 over studies/warp_rates.py's box, slopes 7.2 and
    15.1, just inside their kinds' max_slope (past it the methods missed up to 65 %)."""
    tw = make_node("twisted", "twist", {"rate": 15.0}, location=(-1, 0, 1), children=[
        make_node("t bar", "box", {"size": (0.6, 0.6, 1.6)})])
    bd = make_node("bent", "bend", {"rate": 15.0}, location=(1, 0, 1), children=[
        make_node("b bar", "box", {"size": (0.6, 0.6, 1.6)})])
    return case_scene([tw, bd, make_node("ground", "plane")])


def squashed_at_limit():
    """Issue 24, item 8: a ball and a torus squashed 100:1 (flatten.MAX_SCALE_RATIO), tilted over the
    ground; the ball is traced as an ellipsoid, the torus with its scale in its frame."""
    ball = make_node("coin", "sphere", {"radius": 0.8}, location=(-1, 0, 1), rotation_euler=(0.5, 0.3, 0),
                     scale=(1.0, 1.0, 0.01))
    ring = make_node("flat ring", "torus", {"major_radius": 0.6, "minor_radius": 0.2}, location=(1, 0, 1),
                     rotation_euler=(0.5, -0.3, 0), scale=(1.0, 1.0, 0.01))
    return case_scene([ball, ring, make_node("ground", "plane")])


def thin_wires():
    # wires a fiftieth of a pixel thick at 10 m, strung across the frame in front of a wall
    wires = [make_node(f"wire{i}", "capsule", {"radius": 0.002, "height": 12.0}, location=(0, 6.0 + 0.8 * i, 0.4 + 0.35 * i),
                       rotation_euler=(0, 1.5708 - 0.05 * i, 0)) for i in range(6)]
    wall = make_node("wall", "box", {"size": (20, 0.2, 8)}, location=(0, 12, 2))
    return case_scene(wires + [wall, make_node("ground", "plane")])


def far_hundreds_of_metres():
    # a street of posts out to 600 m: content hundreds of metres away, a few pixels wide
    posts = make_node("posts", "repeat", {"spacing": (0.0, 40.0, 0.0), "count": (0, 15, 0)}, location=(1.5, 320, 0),
                      children=[make_node("post", "cylinder", {"radius": 0.3, "height": 6.0}, location=(0, 0, 3))])
    return case_scene([posts, make_node("ground", "plane", material=Material(checker_size=2.0))],
                  Camera(location=(0, -10, 2.0), rotation_euler=(1.55, 0, 0), lens=60, clip_end=2000.0))


def bumpy_grazing():
    # bumpy ground seen at a grazing angle from just above it
    ground = make_node("ground", "terrain", {"amplitude": 0.4, "frequency": 0.6, "octaves": 5, "seed": 7})
    return case_scene([ground], Camera(location=(0, 0, 0.9), rotation_euler=(math.radians(87.0), 0, 0.2), lens=35,
                                   clip_end=300.0))


def sunk_spheres(n: int = 300, seed: int = 1):
    """Issue 24's held-out scene: a few hundred small spheres (3 to 12 cm) half sunk into a ground
    plane, seen from 25 cm above it looking almost level (pitch 89 degrees). Just below the horizon
    plain sphere tracing stops at its step limit short of the plane: those pixels are the ground
    truth's own misses, not the methods' (metrics.missed_surface's ref_limited)."""
    rng = np.random.default_rng(seed)
    objs = [make_node("ground", "plane", {})]
    for i in range(n):
        x, y = (float(v) for v in rng.uniform(-5.0, 5.0, 2))
        objs.append(make_node(f"pebble {i}", "sphere", {"radius": float(rng.uniform(0.03, 0.12))}, location=(x, y, 0.0)))
    return case_scene(objs, Camera(location=(0, 0, 0.25), rotation_euler=(math.radians(89.0), 0, 0)))


def smooth_rows():
    # rows of smooth blends, each a smooth union of a ball and a box under a smooth subtraction
    rows = []
    for i in range(5):
        blend = make_node(f"blend{i}", "smooth_union", {"k": 0.05 + 0.1 * i}, children=[
            make_node(f"ball{i}", "sphere", {"radius": 0.35}, location=(0.0, 0, 0.35)),
            make_node(f"block{i}", "box", {"size": (0.5, 0.5, 0.5)}, location=(0.35, 0, 0.25))])
        rows.append(make_node(f"row{i}", "smooth_subtraction", {"k": 0.05}, location=(-2.0 + i, 1.0 + 0.6 * i, 0),
                              children=[blend, make_node(f"bore{i}", "cylinder", {"radius": 0.12, "height": 2.0},
                                                         location=(0.1, 0, 0.3), rotation_euler=(1.5708, 0, 0))]))
    return case_scene(rows + [make_node("ground", "plane")])


# the cases, one line each: a table of data, alike in shape
CASES = [
    Case("far_content", "content 2e4 to 9e4 m from the camera", far_content),
    Case("tiny_features", "features of 1e-4 m, 2 mm from the camera", tiny_features),
    # sphere tracing converges linearly at grazing angles: the rows just below the horizon need more
    # than 1024 steps (the methods' limit was 1024 until this case and bumpy_grazing showed it: 1.4 %
    # of the rays ran out, and a row of distant ground went missing; it is 4096 now, which rays in
    # the paper's scenes never reach; the reference takes 8192)
    Case("tiny_shadowed", "the features of 1e-4 m with a sun's shadows", tiny_shadowed),
    Case("grazing_plane", "a plane seen at half a degree, 2 cm above it", grazing_plane),
    Case("inside_solid", "the camera inside a solid sphere", inside_solid),
    Case("inside_hollow", "the camera inside a hollow room (onion)", inside_hollow),
    Case("nonuniform_scale", "scales of 1000:1 (a box), 100:1 (a sphere) and 1:1000 (a plane)", nonuniform_scale),
    Case("deep_tree", "an operator tree 72 levels deep", deep_tree),
    Case("many_primitives", "1200 primitives in one scene", many_primitives),
    Case("ten_thousand", "10,000 primitives on a plane, shadows on", ten_thousand),
    Case("repetition_crossing", "endless repetition whose content crosses its cell", repetition_crossing),
    Case("smooth_extremes", "smooth blends with k = 1e-6 and k = 100", smooth_extremes),
    Case("overshoot", "thin plates behind one another, seen at a grazing angle", overshoot),
    Case("zero_size", "primitives of zero size and a zero scale", zero_size, min_hit_fraction=0.0),
    Case("parameter_extremes", "every primitive with its parameters at the ends of their ranges", parameter_extremes),
    Case("steep_warps", "twist, bend, 64 flutes and a steep terrain (step factors far below 1)", steep_warps,
         max_step_limit_fraction=0.02),
    Case("thin_wires", "wires a fiftieth of a pixel thick, 6 to 10 m away", thin_wires, max_missed_fraction=0.004),
    Case("far_hundreds", "posts from 300 to 900 m away, a few pixels wide", far_hundreds_of_metres),
    Case("bumpy_grazing", "bumpy ground at a grazing angle from 0.9 m above it", bumpy_grazing),
    Case("warps_at_limit", "a twist and a bend at the steepest slopes their kinds allow", warps_at_limit),
    Case("squashed_at_limit", "a ball and a torus squashed 100:1, the most a frame may be stretched",
         squashed_at_limit),
    Case("sunk_spheres", "300 pebbles half sunk in a plane, seen level from 25 cm above it", sunk_spheres,
         max_step_limit_fraction=0.05),
    Case("smooth_rows", "rows of smooth unions under smooth subtractions", smooth_rows),
]


def run_case(renderer: Renderer, case: Case, methods=STRESS_METHODS, size=SIZE) -> dict:
    scene = case.build()
    # the reference converges (8192 steps); the methods run with their own limits
    ref = renderer.render(scene, ground_truth().with_(max_steps=8192), size=size)
    px = size[0] * size[1]
    out = {"name": case.name, "description": case.description, "methods": {}, "node_count": scene.node_count,
           "reference_capped_pixels": ref.stats.capped_pixels}
    # a reference whose loops stopped at the iteration budget (llvmpipe's loop cap) is no reference
    passed = ref.stats.capped_pixels == 0
    nan_total = 0
    for m in methods:
        frame = renderer.render(scene, method_settings(m), size=size)
        nonfinite = int(np.count_nonzero(~np.isfinite(frame.rgba).all(axis=-1)) +
                        np.count_nonzero(~np.isfinite(frame.depth)))
        limited = float(np.count_nonzero(frame.step_limit)) / px
        max_evals = float((frame.steps + frame.shadow_steps).max())
        missed = metrics.missed_surface(ref.depth, frame.depth, ref_limited=ref.step_limit)
        depth = metrics.depth_error(ref.depth, frame.depth)
        capped = frame.stats.capped_pixels + frame.stats.capped_texels
        ok = (nonfinite == 0 and limited <= case.max_step_limit_fraction and capped == 0
              and missed.mean() <= case.max_missed_fraction)
        if m == "sphere":
            ok = ok and frame.hit.mean() >= case.min_hit_fraction
        out["methods"][m] = {"nan_pixels": nonfinite, "step_limit_fraction": limited, "max_evaluations": max_evals,
                             "missed_pixels": int(missed.sum()), "missed_fraction": float(missed.mean()),
                             "depth_max_rel": depth["max_rel"], "depth_median_rel": depth["median_rel"],
                             "hit_fraction": float(frame.hit.mean()), "capped_pixels": capped,
                             "layout": frame.stats.layout,
                             "steps_per_pixel": frame.stats.steps_per_pixel, "passed": bool(ok)}
        passed &= ok
        nan_total += nonfinite
    out["passed"] = bool(passed)
    out["nan_pixels"] = nan_total
    return out


def run(out_dir: Path | None = None, cases=None, progress=lambda s: None) -> dict:
    renderer = Renderer()
    results = []
    for case in cases or CASES:
        progress(case.name)
        results.append(run_case(renderer, case))
    report = {"size": list(SIZE), "methods": list(STRESS_METHODS), "device": renderer.device,
              "passed": all(c["passed"] for c in results), "cases": results}
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_text(out_dir / "report.json", json.dumps(report, indent=1) + "\n")
        atomic_write_text(out_dir / "report.md", summary(report) + "\n")
    return report


def summary(report: dict) -> str:
    header = ["case", "what", "passed"] + [f"{m}: NaN / limit / max evals / missed / depth err"
                                           for m in report["methods"]]
    rows = []
    for c in report["cases"]:
        cells = [c["name"], c["description"], "yes" if c["passed"] else "**NO**"]
        for m in report["methods"]:
            r = c["methods"][m]
            cells.append(f"{r['nan_pixels']} / {100 * r['step_limit_fraction']:.2f} % / {r['max_evaluations']:.0f} / "
                         f"{100 * r['missed_fraction']:.2f} % / {r.get('depth_median_rel', 0.0):.0e}")
        rows.append(cells)
    w, h = report["size"]
    return (f"Stress suite at {w}x{h} on {report['device']}: "
            f"{sum(c['passed'] for c in report['cases'])} of {len(report['cases'])} cases passed.\n\n"
            + markdown_table(header, rows))


def headline(report: dict, table_page, page, command: str) -> str:
    """One line for the README: how many cases passed, and where the table is."""
    from .report import link
    w, h = report["size"]
    failed = [c["name"] for c in report["cases"] if not c["passed"]]
    where = link(table_page, page)
    return (f"{len(report['cases']) - len(failed)} of {len(report['cases'])} cases passed at {w}x{h} on "
            f"{report['device']}, with {', '.join(report['methods'])}"
            + (f" (failed: {', '.join(failed)})" if failed else "") + f": [{where}]({where}). Made by `{command}`.")
