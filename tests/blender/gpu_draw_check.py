"""Run by tests/blender/test_viewport_bpy.py in a process of its own (a bpy that can draw without a
window: bpy 5.3's gpu.init()): the add-on's viewport draw code into an offscreen framebuffer over a
grey "mesh" quad at depth 0.5. Prints the pixels it checks as JSON, or {"skip": why}. In a process
of its own because Blender's GPU context must stay current on the thread that made it, where the
test process's moderngl contexts come and go."""
from __future__ import annotations

import json
import sys

import numpy as np



def main() -> None:
    import bpy  # noqa: F401
    import gpu
    if not hasattr(gpu, "init"):
        print(json.dumps({"skip": "no gpu.init"}))
        return
    try:
        gpu.init()
    except SystemError as e:
        print(json.dumps({"skip": f"gpu.init failed: {e}"}))
        return
    from gpu_extras.batch import batch_for_shader
    from mathutils import Matrix
    from addon.blender import viewport
    w, h = 16, 8
    colour = np.zeros((h, w, 4), np.float32)
    colour[..., 0], colour[..., 3] = 1.0, 1.0                       # linear red
    depth = np.full((h, w), 0.25, np.float32)
    depth[:, w // 2:] = 0.75                                          # the right half behind the mesh
    depth[:2] = 1.0                                                   # the bottom rows: nothing hit
    off = gpu.types.GPUOffScreen(w, h)
    try:
        with off.bind():
            fb = gpu.state.active_framebuffer_get()
            fb.clear(color=(0.0, 0.0, 1.0, 1.0), depth=1.0)
            flat = gpu.shader.from_builtin("UNIFORM_COLOR")
            quad = batch_for_shader(flat, "TRI_STRIP", {"pos": ((-1, -1, 0), (1, -1, 0), (-1, 1, 0), (1, 1, 0))})
            gpu.state.depth_test_set("LESS_EQUAL")
            gpu.state.depth_mask_set(True)
            with gpu.matrix.push_pop(), gpu.matrix.push_pop_projection():
                gpu.matrix.load_identity()
                gpu.matrix.load_projection_matrix(Matrix.Identity(4))
                flat.bind()
                flat.uniform_float("color", (0.5, 0.5, 0.5, 1.0))
                quad.draw(flat)
            viewport.draw_frame(viewport.DrawnFrame(colour, depth))
            pixels = np.array(fb.read_color(0, 0, w, h, 4, 0, "FLOAT").to_list(), np.float32).reshape(h, w, 4)
    finally:
        off.free()
    print(json.dumps({"front": pixels[4, 2, :3].tolist(), "behind": pixels[4, 12, :3].tolist(),
                      "nothing": pixels[0, 2, :3].tolist(), "renderer": gpu.platform.renderer_get()}))


if __name__ == "__main__":
    main()
    sys.stdout.flush()
