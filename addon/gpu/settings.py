"""Tracer settings: one typed dataclass for every method's parameters, validated once."""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

from ..core.errors import RenderError

METHODS = ("sphere", "enhanced", "relaxed", "ipr", "skipping")
BENCH_ONLY_METHODS = ("oracle",)
HEAD_START_MODES = ("conservative", "paper")
FULL_TRACES = ("relaxed", "sphere")


@dataclass(frozen=True)
class TraceSettings:
    method: str = "sphere"
    max_steps: int = 4096            # primary-ray step limit (grazing rays converge linearly: below)
    hit_eps: float = 0.05            # hit threshold as a fraction of the pixel footprint
    shadow_max_steps: int = 256
    shadow_hardness_max: float = 1e4
    ao_distance: float = 0.5         # metres the ambient occlusion looks out along the normal
    tile_size: int = 1024            # largest square drawn by one call (GPU watchdogs)
    project_hits: int = 0            # extra t += f(p) steps after a hit (consistent normals)
    bounds: bool = False             # map() also skips subtrees and cutters by their bounds (see README)
    cull: bool = False               # evaluate, per tile of rays and per shadow ray, only what can reach it
    profile_cut: int = 0             # profiling only (eval/profile.py): parts of the full pass left out
    count_primitives: bool = False   # instrumented build: count primitive evaluations per pixel
    shadow_count: int = 0            # diagnostics only (eval/shadow_budget.py): which shadow steps count
    relax_b: float = 0.3             # auto-relaxation: weight of the newest slope sample
    omega_max: float = 1.99          # auto-relaxation: cap on the over-relaxation factor
    full_trace: str = "relaxed"      # skipping: how the full pass traces from the head start
    omega: float = 1.5               # enhanced: the over-relaxation factor (the paper's "0.5" read as 1.5)
    ipr_levels: int = 4              # ipr: pyramid levels, texels of 2^levels .. 2 pixels
    oracle_margin: float = 2.0       # oracle: rays start this many pixel footprints before the true hit
    # -- the pre-pass of the head-start methods (skipping)
    prepass: bool = True             # off: rays start at the camera (the full pass alone)
    lowres_factor: int = 4           # the pre-pass runs at 1/factor of the resolution per axis
    head_start: str = "conservative" # "paper": inflated SDFs + early epsilon; "conservative": cone test
    scaling: bool = True             # paper mode: inflate each primitive about its origin
    scale_factor: float = 1.005      # the inflation s (deflation 1/s where the camera is inside)
    early_termination: bool = True   # paper mode: stop at early_eps instead of the hit threshold
    early_eps: float = 0.05          # scene units
    early_eps_footprint: float = 0.0 # if > 0: early termination at this multiple of the low-res footprint
    cone_eps: float = 0.5            # conservative mode: stop when the cone is this many pixels from a surface
    validate_start: bool = True      # a head start inside a surface restarts the ray from the camera
    prepass_max_steps: int = 512
    shadow_prepass: bool = True      # shadow rays in the pre-pass give the full pass its start
    shadow_cutoff: float = 0.01      # accelerated shadows stop once the penumbra estimate is below this

    def validated(self) -> "TraceSettings":
        if self.method not in METHODS + BENCH_ONLY_METHODS:
            raise RenderError(f"unknown method '{self.method}' (choose from {', '.join(METHODS)})")
        _range(self, "max_steps", 1, 1_000_000)
        _range(self, "hit_eps", 1e-6, 100.0)
        _range(self, "shadow_max_steps", 1, 1_000_000)
        _range(self, "tile_size", 16, 1 << 15)
        _range(self, "ao_distance", 1e-4, 1e4)
        _range(self, "project_hits", 0, 8)
        _range(self, "lowres_factor", 2, 8)
        _range(self, "relax_b", 0.0, 1.0)
        _range(self, "omega_max", 1.0, 2.0)
        _range(self, "omega", 1.0, 2.0)
        _range(self, "ipr_levels", 1, 6)
        _range(self, "oracle_margin", 0.0, 1e3)
        if self.full_trace not in FULL_TRACES:
            raise RenderError(f"unknown full-pass tracer '{self.full_trace}' (choose from {', '.join(FULL_TRACES)})")
        if self.head_start not in HEAD_START_MODES:
            raise RenderError(f"unknown head start mode '{self.head_start}' (choose from {', '.join(HEAD_START_MODES)})")
        _range(self, "scale_factor", 1.0, 2.0)
        _range(self, "early_eps", 1e-6, 1e3)
        _range(self, "early_eps_footprint", 0.0, 1e3)
        _range(self, "cone_eps", 1e-3, 100.0)
        _range(self, "prepass_max_steps", 1, 1_000_000)
        _range(self, "shadow_cutoff", 0.0, 0.5)
        _range(self, "profile_cut", 0, 15)
        _range(self, "shadow_count", 0, 3)
        return self

    def with_(self, **changes) -> "TraceSettings":
        return replace(self, **changes).validated()

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))


def _range(s: TraceSettings, name: str, lo, hi):
    v = getattr(s, name)
    if not (lo <= v <= hi):
        raise RenderError(f"setting {name} = {v!r} is out of range [{lo}, {hi}]")


def method_defaults(method: str) -> TraceSettings:
    """The settings a user gets when naming only the method."""
    if method == "sphere":
        return ground_truth()
    if method == "skipping":
        return TraceSettings(method=method, **SKIPPING_DEFAULTS).validated()
    return TraceSettings(method=method).validated()


# The accelerated method's own defaults, chosen from the measurements in the README.
SKIPPING_DEFAULTS = dict(hit_eps=0.05, project_hits=0)


def ground_truth() -> TraceSettings:
    """The converged reference: tight threshold, high step limit."""
    return TraceSettings(method="sphere", max_steps=4096, hit_eps=0.05)


CONVERGED_SPP = 16


def converged() -> TraceSettings:
    """The converged image every method's error is measured against (with CONVERGED_SPP samples per
    pixel): sphere tracing to a hit threshold of 0.01 of the footprint, 4096 steps, 1024 shadow steps."""
    return TraceSettings(method="sphere", max_steps=4096, hit_eps=0.01, shadow_max_steps=1024)
