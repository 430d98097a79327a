"""A rendered frame: linear RGBA, depth, per-pixel step counts and the stats of the contract."""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field

import numpy as np

from ..core.constants import NO_HIT_DEPTH
from .settings import TraceSettings


@dataclass
class Steps:
    """SDF evaluations of the tracing loops, summed over the frame."""
    prepass: float = 0.0             # the passes before the full one (pre-pass, pyramid)
    primary: float = 0.0
    shadow: float = 0.0
    total: float = 0.0


@dataclass
class PrepassSteps:
    primary: float = 0.0
    shadow: float = 0.0


@dataclass
class PrimitiveEvaluations:
    """Primitive evaluations of the instrumented build (TraceSettings.count_primitives)."""
    prepass: float
    full: float
    total: float
    per_pixel: float


@dataclass
class FrameStats:
    """A frame's statistics; to_dict() is the stats JSON of the contract (DESIGN.md: `--stats`,
    the preview image's `sdf_stats`). Optional fields are left out of it while unset."""
    method: str
    width: int
    height: int
    spp: int
    frame_ms: float = 0.0            # upload to read-back
    steps: Steps = field(default_factory=Steps)
    prepass_steps: PrepassSteps = field(default_factory=PrepassSteps)
    steps_per_pixel: float = 0.0     # steps.total / pixels
    program_compiles: int = 0        # programs compiled so far in this process
    device: str = ""                 # the GL renderer string
    compiles_this_frame: int = 0
    compile_ms: float = 0.0
    pass_ms: dict[str, float] = field(default_factory=dict)
    step_limit_samples: int = 0
    untraced_samples: int = 0        # samples a head start proved to see nothing
    untraced_fraction: float = 0.0
    bounds: bool = False
    nan_pixels: int = 0
    node_count: int = 0
    topology: str = ""               # the hash that keys the program cache
    settings: TraceSettings = field(default_factory=TraceSettings)
    shadows: bool = False
    prepare_ms: float = 0.0          # the CPU work before any GL call: code and data brought up to date
    prepare_cpu_ms: float = 0.0
    code_generated: bool = True
    nodes_repacked: int = 0
    primitive_evaluations: PrimitiveEvaluations | None = None   # the instrumented build only
    # pixels (full pass) and texels (passes before it) whose loops stopped at the iteration budget
    # (constants.ITER_BUDGET, short of llvmpipe's loop cap): their image is not the method's
    capped_pixels: int = 0
    capped_texels: int = 0
    layout: str = "written"          # the program: written (every node in the code) or instanced
    shapes: int | None = None        # instanced: shapes the program holds code for
    lists: dict | None = None        # instanced: the region lists (build ms, entries, slots of tiles and cells)
    gpu_model: dict | None = None    # the benchmark: what a GPU's warps pay (studies/gpu_model.py)
    # set by whoever times or shows the frame after the render
    call_ms: float | None = None                 # the live preview: the call, with read-back and stats
    frame_ms_runs: list[float] | None = None     # the benchmark: each round's time (frame_ms is the fastest)
    compiles: int | None = None                  # the benchmark: programs its row compiled
    accumulated_samples: int | None = None       # the live preview: samples in the image shown
    frame: int | None = None                     # a frame range: the scene frame this image shows

    def to_dict(self) -> dict:
        return {k: v for k, v in asdict(self).items() if v is not None}


@dataclass
class Frame:
    rgba: np.ndarray                 # (H, W, 4) float32, linear, bottom row first
    depth: np.ndarray                # (H, W) float32, camera-space depth; NO_HIT_DEPTH where nothing was hit
    steps: np.ndarray                # (H, W) primary-ray SDF evaluations in the full pass, summed over samples
    shadow_steps: np.ndarray         # (H, W) shadow-ray evaluations in the full pass
    step_limit: np.ndarray           # (H, W) samples that ended at the step limit
    stats: FrameStats
    low: dict[str, np.ndarray] = field(default_factory=dict)   # pre-pass outputs, e.g. head_start, steps
    primitive_counts: np.ndarray | None = None   # (H, W) primitive evaluations per pixel (instrumented builds)
    capped: np.ndarray | None = None             # (H, W) bool: a loop stopped at the iteration budget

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
        return json.dumps(self.stats.to_dict(), indent=2, sort_keys=False)

    def top_down(self, a: np.ndarray) -> np.ndarray:
        """The array flipped to top row first (image files, matplotlib)."""
        return np.ascontiguousarray(a[::-1])
