"""Uneven scale (issue 24, item 8): how far an object's scale may be stretched on one axis before
its field stops being one a sphere tracer can render.

    python -m addon scale-ratio [--size 160x90] [--out docs/scale_ratio.md]

A frame whose axes are scaled unevenly (and whose kind cannot take the scale into its parameters,
`catalog`'s absorb_scale) is evaluated as the local field times the frame's smallest singular
value: a lower bound on the distance, so no ray passes through it, but at a ratio R the field beside
the flattened object is up to R times below the distance, and the hit test (a fraction of the
pixel's footprint) fires in the air around it: at 1e-8 a sphere squashed to a disc became an
infinite plane for every method and a dark quad with culling (which cuts it off at the bound's
tiles). Per ratio and method: the pixels whose depth disagrees (by more than 1 %, or one hits
where the other does not) with the same disc as an ellipsoid (whose kind absorbs the scale: its
field is its own). A sphere scaled unevenly is traced as the ellipsoid of those radii now (its
kind absorbs the scale); "sphere, scale in its frame" (a checker keeps it there) shows how every
kind that cannot absorb it is traced. `MAX_SCALE_RATIO` in core/flatten.py (100) is where the
methods still agree with one another; the ellipsoid's halo is still small there and the frame's is
not, which the table says."""
from __future__ import annotations

import numpy as np

RATIOS = (1.0, 10.0, 50.0, 100.0, 200.0, 1e3, 1e4, 1e8)
METHODS = ("sphere", "enhanced", "relaxed", "ipr", "skipping", "skipping:cull=true")


def scene(ratio: float, kind: str = "sphere"):
    """A ball of radius 0.8 squashed by `ratio` along its Z (as a scaled sphere, or as an ellipsoid of
    that size), tilted, over a ground plane, seen from above at an angle."""
    from ..core.scene import Material, make_node
    from . import stress
    s = 1.0 / ratio
    if kind.startswith("sphere"):
        # a checker keeps the scale in the frame (its squares are measured there): the field times the
        # smallest factor, as every kind that cannot absorb the scale is traced
        mat = Material(checker_size=0.2) if kind == UNABSORBED else Material()
        disc = make_node("disc", "sphere", {"radius": 0.8}, location=(0, 0, 0.8), rotation_euler=ROTATION,
                         scale=(1.0, 1.0, s), material=mat)
    else:
        disc = make_node("disc", "ellipsoid", {"size": (1.6, 1.6, 1.6 * s)}, location=(0, 0, 0.8),
                         rotation_euler=ROTATION)
    return stress.case_scene([disc, make_node("ground", "plane")])


ROTATION = (0.5, 0.3, 0.0)
UNABSORBED = "sphere, scale in its frame"
KINDS = ("sphere", UNABSORBED, "ellipsoid")


def analytic_depth(ratio: float, size) -> np.ndarray:
    """The true depth of every pixel's centre ray (float64): the nearer of the squashed ball (a
    ray-ellipsoid quadratic in the ball's unscaled frame) and the plane z = 0."""
    from ..core.camera import pixel_rays
    from ..core.constants import NO_HIT_DEPTH
    from ..core.mathutil import affine_inverse
    sc = scene(ratio)
    w, h = size
    ys, xs = np.mgrid[0:h, 0:w]
    px = np.stack([xs.ravel() + 0.5, ys.ravel() + 0.5], axis=1)
    ro, rd, tmin, zscale = pixel_rays(sc.camera, w, h, px)
    inv = affine_inverse(sc.objects[0].transform.matrix())
    o = ro @ inv[:3, :3].T + inv[:3, 3]
    d = rd @ inv[:3, :3].T
    a, b, c = (d * d).sum(1), 2.0 * (o * d).sum(1), (o * o).sum(1) - 0.8 ** 2
    disc = b * b - 4.0 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        t_ball = np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0.0))) / (2.0 * a), np.inf)
        t_plane = np.where(rd[:, 2] < 0, -ro[:, 2] / rd[:, 2], np.inf)
    t_ball = np.where(t_ball >= tmin, t_ball, np.inf)
    t = np.minimum(t_ball, t_plane)
    t = np.where(t <= sc.camera.clip_end / zscale, t, np.inf)
    return np.where(np.isfinite(t), t * zscale, NO_HIT_DEPTH).reshape(h, w)


def _disagree(ref_depth, depth) -> np.ndarray:
    from ..eval.metrics import NO_HIT
    rh, th = ref_depth < NO_HIT, depth < NO_HIT
    off = np.abs(depth.astype(np.float64) - ref_depth) > 0.01 * np.abs(ref_depth)
    return (rh != th) | (rh & th & off)


def measure(size=(160, 90), ratios=RATIOS, methods=METHODS, kinds=KINDS) -> list[dict]:
    from ..core import flatten
    from ..gpu.renderer import Renderer
    from . import stress
    rows = []
    r = Renderer()
    old = flatten.MAX_SCALE_RATIO
    flatten.MAX_SCALE_RATIO = float("inf")          # render past the limit, to show what it guards
    try:
        for kind in kinds:
            for ratio in ratios:
                ref = analytic_depth(ratio, size)
                row = {"kind": kind, "ratio": ratio}
                for m in methods:
                    f = r.render(scene(ratio, kind), stress.method_settings(m), size=size)
                    row[m] = float(_disagree(ref, f.depth).mean())
                rows.append(row)
    finally:
        flatten.MAX_SCALE_RATIO = old
        r.release()
    return rows


def table(rows, methods=METHODS) -> str:
    lines = ["| squashed as | ratio | " + " | ".join(methods) + " |", "|---|---|" + "---|" * len(methods)]
    for x in rows:
        lines.append(f"| {x['kind']} | {x['ratio']:.0e} | " + " | ".join(f"{100 * x[m]:.2f} %" for m in methods) + " |")
    return "\n".join(lines)


def page(command: str, text: str) -> str:
    """The page: the command that made it (`command`), what it measures and the table `text`."""
    return (f"# Uneven scale (issue 24, item 8)\n\n`{command}`, llvmpipe: a ball of radius 0.8 squashed by the ratio "
            f"along one axis, tilted over a ground plane. Per method, the pixels whose depth disagrees by more than "
            f"1 % with the analytic one (or one hits where the other does not), rendered past the limit "
            f"(flatten.MAX_SCALE_RATIO = 100, which refuses the rows beyond it).\n\n{text}\n")
