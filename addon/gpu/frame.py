"""A rendered frame: linear RGBA, depth, per-pixel step counts and the stats of the contract."""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from ..core.constants import NO_HIT_DEPTH


@dataclass
class Frame:
    rgba: np.ndarray                 # (H, W, 4) float32, linear, bottom row first
    depth: np.ndarray                # (H, W) float32, camera-space depth; NO_HIT_DEPTH where nothing was hit
    steps: np.ndarray                # (H, W) primary-ray SDF evaluations in the full pass, summed over samples
    shadow_steps: np.ndarray         # (H, W) shadow-ray evaluations in the full pass
    step_limit: np.ndarray           # (H, W) samples that ended at the step limit
    stats: dict = field(default_factory=dict)
    low: dict[str, np.ndarray] = field(default_factory=dict)   # pre-pass outputs, e.g. head_start, steps

    @property
    def width(self) -> int:
        return self.rgba.shape[1]

    @property
    def height(self) -> int:
        return self.rgba.shape[0]

    @property
    def hit(self) -> np.ndarray:
        return self.depth < 0.5 * NO_HIT_DEPTH

    def stats_json(self) -> str:
        return json.dumps(self.stats, indent=2, sort_keys=False)

    def top_down(self, a: np.ndarray) -> np.ndarray:
        """The array flipped to top row first (image files, matplotlib)."""
        return np.ascontiguousarray(a[::-1])
