"""A picture of the viewport preview composited by the add-on's own drawing code, without a window.

    .venv-matrix/bpy-5.3.1/bin/python -m addon.blender.studies.viewport_shot --out docs/images/viewport_preview.png

Needs a bpy that can draw in background mode (bpy 5.3's gpu.init(); `make matrix-venvs` makes
one). A scene of SDF primitives is traced from a viewport-like view (a perspective window matrix,
core/viewcam.py), then drawn by blender/viewport.draw_frame into an offscreen framebuffer over
what a viewport would hold: its background, a floor grid and a mesh cube that passes through the
SDF ball, so the depth test shows the two interleaving (the grid and the cube are drawn here with
Blender's builtin shader, standing in for Blender's own overlays and meshes).
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np


def _scene():
    from ...core.scene import Light, Material, RenderSettings, Scene, World, make_node
    objs = (make_node("ball", "sphere", {"radius": 0.6}, location=(0.0, 0.0, 0.7),
                      material=Material(color=(0.8, 0.25, 0.15))),
            make_node("ring", "torus", {"major_radius": 0.5, "minor_radius": 0.15}, location=(-1.6, 0.4, 0.5),
                      rotation_euler=(1.1, 0.0, 0.3), material=Material(color=(0.2, 0.55, 0.8))),
            make_node("block", "round_box", {"size": (0.8, 0.8, 0.8), "radius": 0.1}, location=(1.6, 0.6, 0.45),
                      rotation_euler=(0.0, 0.0, 0.5), material=Material(color=(0.85, 0.75, 0.3))))
    return Scene(name="viewport", lights=(Light(type="SUN", rotation_euler=(0.7, 0.2, 0.6), energy=3.0, angle=0.1),),
                 world=World(color=(0.05, 0.05, 0.06)), render=RenderSettings(shadows=True), objects=objs)


def _view(size):
    from ...core.mathutil import affine_inverse, trs_matrix
    w, h = size
    view = affine_inverse(trs_matrix((0.6, -5.5, 2.6), (math.radians(66.0), 0.0, math.radians(6.0)), (1, 1, 1)))
    n, f, half_w = 0.1, 100.0, 0.5
    half_h = half_w * h / w
    l, r, b, t = -half_w * n, half_w * n, -half_h * n, half_h * n
    window = np.array([[2 * n / (r - l), 0, 0, 0], [0, 2 * n / (t - b), 0, 0],
                       [0, 0, -(f + n) / (f - n), -2 * f * n / (f - n)], [0, 0, -1, 0]], dtype=np.float64)
    return view, window



def make(out, size=(960, 540)) -> Path:
    import bpy  # noqa: F401  (gpu and mathutils come with it)
    import gpu
    from gpu_extras.batch import batch_for_shader
    from mathutils import Matrix

    from ...core.imagefile import srgb_decode, write_png
    from ...core.viewcam import view_camera, window_depth
    from ...gpu.renderer import Renderer
    from .. import viewport
    w, h = size
    view, window = _view(size)
    cam, dm = view_camera(view, window)
    import dataclasses
    import threading
    scene = dataclasses.replace(_scene(), camera=cam)
    # the tracer on a thread of its own (its EGL context current there), as the preview's GL thread
    # is: Blender's GPU context stays current on this one
    done: dict = {}

    def trace():
        r = Renderer()
        try:
            done["frame"] = r.render(scene.with_render(spp=4), size=size)
        finally:
            r.release()
    t = threading.Thread(target=trace)
    t.start()
    t.join()
    frame = done["frame"]
    gpu.init()
    drawn = viewport.DrawnFrame(frame.rgba, window_depth(frame.depth, dm).astype(np.float32))
    off = gpu.types.GPUOffScreen(w, h)
    try:
        with off.bind():
            fb = gpu.state.active_framebuffer_get()
            fb.clear(color=(0.19, 0.19, 0.19, 1.0), depth=1.0)        # Blender's viewport grey (display)
            flat = gpu.shader.from_builtin("UNIFORM_COLOR")
            gpu.state.depth_test_set("LESS_EQUAL")
            gpu.state.depth_mask_set(True)
            with gpu.matrix.push_pop(), gpu.matrix.push_pop_projection():
                gpu.matrix.load_matrix(Matrix([list(row) for row in view]))
                gpu.matrix.load_projection_matrix(Matrix([list(row) for row in window]))
                flat.bind()
                lines = []
                for i in range(-6, 7):
                    lines += [(i, -6, 0), (i, 6, 0), (-6, i, 0), (6, i, 0)]
                flat.uniform_float("color", (0.29, 0.29, 0.29, 1.0))
                batch_for_shader(flat, "LINES", {"pos": lines}).draw(flat)
                # a mesh cube through the SDF ball: its faces in three greys, as solid shading draws them
                c, s = np.array([0.35, -0.35, 0.55]), 0.35
                for axis, grey in ((0, 0.62), (1, 0.5), (2, 0.75)):
                    for sign in (-1.0, 1.0):
                        u, v = [a for a in range(3) if a != axis]
                        quad = []
                        for du, dv in ((-1, -1), (1, -1), (-1, 1), (1, 1)):
                            p = c.copy()
                            p[axis] += sign * s
                            p[u] += du * s
                            p[v] += dv * s
                            quad.append(tuple(p))
                        flat.uniform_float("color", (grey, grey, grey, 1.0))
                        batch_for_shader(flat, "TRI_STRIP", {"pos": quad}).draw(flat)
            viewport.draw_frame(drawn)
            pixels = np.array(fb.read_color(0, 0, w, h, 4, 0, "FLOAT").to_list(), np.float32).reshape(h, w, 4)
    finally:
        off.free()
    pixels[..., 3] = 1.0
    return write_png(Path(out), srgb_decode(np.clip(pixels, 0.0, 1.0)))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--size", default="960x540")
    a = ap.parse_args()
    print(make(a.out, tuple(int(v) for v in a.size.split("x"))))
