"""What a GPU would pay for a frame, from the per-pixel counts llvmpipe gives exactly.

A GPU runs a warp of lanes in lockstep: a loop runs until its slowest lane is done, so a warp
pays the maximum over its lanes of the evaluations (and of the steps) they need, not their
average. The model sums, over the frame's warps of 8 x 4 pixels (32 lanes, NVIDIA's warp; AMD's
64-lane waves are two of them), the largest count of each warp, and gives it per pixel: the
evaluations a pixel pays while its warp waits for its slowest lane. The pre-pass is a dispatch of
its own, in warps of 8 x 4 texels. With tile lists a warp's lanes share their tile's list, so a
lane's count is its steps times the list's length and the model is exact; with cell lists, lanes in
different cells walk different lists, and a warp's loop runs to the longest of them at every step,
which the per-lane totals can only bound from below.

The same sum over groups of 4 x 2 pixels (two 2 x 2 quads: llvmpipe's 8 lanes of 32 bits at 256
bits) is what llvmpipe's own SIMD pays; its ratio to the average count (`divergence`) says how much
a group waits for its slowest lanes.
"""
from __future__ import annotations

import numpy as np

WARP = (8, 4)                # pixels across, down: 32 lanes
LLVMPIPE = (4, 2)            # 8 lanes of 32 bits


def group_cost(per_pixel: np.ndarray, group=WARP) -> float:
    """Sum over groups of `group` pixels of the group's largest count, times its lanes: the frame's
    cost when every group waits for its slowest lane (a partial group at an edge pays for the lanes
    it has)."""
    a = np.asarray(per_pixel, dtype=np.float64)
    h, w = a.shape
    gw, gh = group
    pad = np.zeros((-(-h // gh) * gh, -(-w // gw) * gw))
    pad[:h, :w] = a
    lanes = np.zeros_like(pad)
    lanes[:h, :w] = 1.0
    blocks = pad.reshape(pad.shape[0] // gh, gh, pad.shape[1] // gw, gw)
    live = lanes.reshape(blocks.shape).sum(axis=(1, 3))
    return float((blocks.max(axis=(1, 3)) * live).sum())


def frame_model(frame, prepass_counts: np.ndarray | None = None, prepass_steps: np.ndarray | None = None) -> dict:
    """Per pixel of the frame: primitive evaluations and SDF steps, as the average lane, a GPU warp of
    8 x 4 and llvmpipe's 8 lanes pay them. `frame` is an instrumented frame (TraceSettings.count_primitives);
    the pre-pass's per-texel counts (frame.low["prepass_steps"]: steps, shadow steps, primitives) are
    read from it when present."""
    pixels = frame.width * frame.height
    evals = frame.primitive_counts if frame.primitive_counts is not None else np.zeros_like(frame.steps)
    steps = frame.steps + frame.shadow_steps
    low = frame.low.get("prepass_steps")
    pre_e = low[..., 2] if low is not None else None
    pre_s = (low[..., 0] + low[..., 1]) if low is not None else None
    out = {}
    for name, full, pre in (("evaluations", evals, pre_e), ("steps", steps, pre_s)):
        mean = float(full.astype(np.float64).sum()) + (float(pre.astype(np.float64).sum()) if pre is not None else 0.0)
        warp = group_cost(full, WARP) + (group_cost(pre, WARP) if pre is not None else 0.0)
        simd = group_cost(full, LLVMPIPE) + (group_cost(pre, LLVMPIPE) if pre is not None else 0.0)
        out[name] = {"mean": mean / pixels, "warp_8x4": warp / pixels, "llvmpipe_4x2": simd / pixels,
                     "divergence_8x4": warp / mean if mean > 0 else 1.0}
    return out
