"""Tracer settings: one typed dataclass for every method's parameters, validated once."""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

from ..core.errors import RenderError
from ..core.fields import Applies, Field, described, value
from . import methods as _methods

METHODS = _methods.offered()                                          # in the catalog's order
BENCH_ONLY_METHODS = _methods.of_role(_methods.Role.INSTRUMENT)
HEAD_START_MODES = ("conservative", "paper")
FULL_TRACES = ("relaxed", "sphere")
LAYOUTS = ("auto", "written", "instanced")
SHADOW_PREPASS = ("auto", "on", "off")
# auto layout: a scene of this many nodes or more is instanced. Measured (bench --scaling --threshold,
# docs/scaling/results.md): at about 50 nodes the written program's first frame, and every object added
# after it, costs 3.8 to 5.1 s against 0.2 to 0.7 s, while its warm frame is 1.5 to 3.3x faster; from
# 64 on a grid of four kinds its frames are slower too. Back to written only below three quarters of
# it while the same scene is edited, so an edit at the edge compiles once.
INSTANCED_FROM = 48
#: ... and only where operators nest at most this deep (an instanced program's compile time grows
#: exponentially with the depth: 1.6 s at 6 levels of the stress case deep_tree, 8.4 s at 9)
INSTANCED_MAX_DEPTH = 6
LISTS = ("both", "tiles", "cells", "none")


# the head start's two modes: what each one reads (the panel shows these only then, the command line says so)
_PAPER, _CONSERVATIVE = Applies("head_start", ("paper",)), Applies("head_start", ("conservative",))


def setting(default, help: str, lo=None, hi=None, **kw):
    """A tracer setting: its default and its description (core/fields.py), from which validation,
    the command line (addon/commands/common.py), the benchmark's SETTING=VALUE overrides (studies/bench.py) and
    Blender's panel properties (blender/properties.py) derive."""
    return value(default, help, min=lo, max=hi, **kw)


@described
@dataclass(frozen=True)
class TraceSettings:
    """The tracer's settings; the defaults are the ground truth's (sphere tracing) and the shipped
    method's alike."""
    method: str = setting(_methods.GROUND_TRUTH, f"tracing method; {_methods.GROUND_TRUTH} is the ground truth",
                          choices=METHODS + BENCH_ONLY_METHODS, hidden=BENCH_ONLY_METHODS, noun="method")
    # grazing rays converge linearly, so the limit is high: no ray of the paper's scenes reaches 1024
    max_steps: int = setting(4096, "primary-ray step limit", lo=1, hi=1_000_000, cli="main")
    hit_eps: float = setting(0.05, "hit threshold as a fraction of the pixel footprint", lo=1e-6, hi=100.0,
                             cli="main")
    shadow_max_steps: int = setting(256, "shadow-ray step limit", lo=1, hi=1_000_000)
    shadow_hardness_max: float = setting(1e4, "cap on a light's shadow hardness (distance over its radius)",
                                         lo=1.0, hi=1e6)
    ao_distance: float = setting(0.5, "how far the ambient occlusion looks out along the normal", lo=1e-4, hi=1e4,
                                 unit="m")
    tile_size: int = setting(1024, "largest square drawn by one call (GPU watchdogs)", lo=16, hi=1 << 15)
    project_hits: int = setting(0, "extra t += f(p) steps after a hit (consistent normals)", lo=0, hi=8)
    cull: bool = setting(False, "written programs: evaluate, per 4x4 tile of rays and per shadow ray, only what can "
                                "reach it (fewer evaluations; slower on a CPU driver: docs/performance.md)", cli="main")
    bounds: bool = setting(False, "map() skips a subtree while its bounding box is farther than the best distance "
                                  "so far (written programs)", cli="main")
    layout: str = setting("auto", "how the program holds the scene: written (every node in the code: fastest for "
                                  "small scenes, compiles on every change of structure), instanced (code per shape, "
                                  "objects as data: adding, deleting or reordering objects compiles nothing), or "
                                  f"auto (instanced from {INSTANCED_FROM} nodes on where operators nest at most "
                                  f"{INSTANCED_MAX_DEPTH} deep)",
                          choices=LAYOUTS, noun="program layout", cli="main")
    lists: str = setting("both", "instanced programs: members evaluated from per-tile lists (primary rays), "
                                 "per-cell lists (shadows, occlusion, normals' neighbours), both, or none "
                                 "(every member everywhere)", choices=LISTS, noun="region lists", cli="main")
    profile_cut: int = setting(0, "profiling only (studies/profile.py): parts of the full pass left out", lo=0, hi=15)
    count_primitives: bool = setting(False, "instrumented build: count primitive evaluations per pixel")
    shadow_count: int = setting(0, "diagnostics only (studies/shadow_budget.py): which shadow steps count", lo=0, hi=3)
    relax_b: float = setting(0.3, "auto-relaxation: weight of the newest slope sample", lo=0.0, hi=1.0)
    omega_max: float = setting(1.99, "auto-relaxation: cap on the over-relaxation factor", lo=1.0, hi=2.0)
    full_trace: str = setting("relaxed", "how the full pass traces from the head start", choices=FULL_TRACES,
                              noun="full-pass tracer", cli="skipping")
    omega: float = setting(1.5, "enhanced: the over-relaxation factor (the paper's \"0.5\" read as 1.5)",
                           lo=1.0, hi=2.0)
    ipr_levels: int = setting(4, "ipr: pyramid levels, texels of 2^levels .. 2 pixels", lo=1, hi=6)
    oracle_margin: float = setting(2.0, "oracle: rays start this many pixel footprints before the true hit",
                                   lo=0.0, hi=1e3)
    # -- the pre-pass of the head-start methods (skipping)
    prepass: bool = setting(True, "off: rays start at the camera (the full pass alone)")
    lowres_factor: int = setting(4, "the pre-pass runs at 1/N of the resolution per axis", lo=2, hi=8,
                                 cli="skipping")
    head_start: str = setting("conservative", "conservative: a cone test that never passes a surface; paper: "
                                              "inflated SDFs with early termination",
                              choices=HEAD_START_MODES, noun="head start mode", cli="skipping")
    scaling: bool = setting(True, "SDF scaling in the pre-pass (paper mode; off for the ablation)", cli="skipping",
                            applies=_PAPER)
    scale_factor: float = setting(1.005, "pre-pass inflation s of every primitive about its origin (paper mode; "
                                         "deflation 1/s where the camera is inside)", lo=1.0, hi=2.0, cli="skipping",
                                 applies=_PAPER)
    early_termination: bool = setting(True, "early termination: the pre-pass stops at the early epsilon, "
                                            "not the hit threshold (paper mode; off for the ablation)", cli="skipping",
                                     applies=_PAPER)
    early_eps: float = setting(0.05, "early-termination distance (paper mode)", lo=1e-6, hi=1e3, unit="m",
                               cli="skipping", applies=_PAPER)
    early_eps_footprint: float = setting(0.0, "paper mode: early termination at this many low-res pixel "
                                              "footprints instead of the early epsilon (0: off)", lo=0.0, hi=1e3,
                                         cli="skipping", applies=_PAPER)
    cone_eps: float = setting(0.5, "conservative mode: stop when the cone is this many pixels from a surface",
                              lo=1e-3, hi=100.0, applies=_CONSERVATIVE)
    validate_start: bool = setting(True, "a head start inside a surface restarts the ray from the camera")
    prepass_max_steps: int = setting(512, "pre-pass step limit", lo=1, hi=1_000_000)
    shadow_prepass: str = setting("auto", "shadow rays in the pre-pass give the full pass's shadow rays their start: "
                                          "on, off, or auto (off on a software rasteriser, where reading each "
                                          "light's record costs more than the steps it saves: docs/benchmark.md)",
                                  choices=SHADOW_PREPASS, noun="shadow pre-pass setting")
    shadow_cutoff: float = setting(0.01, "accelerated shadows stop once the penumbra estimate is below this",
                                   lo=0.0, hi=0.5)

    def validated(self) -> "TraceSettings":
        for name, fd in self.FIELDS.items():
            fd.validate(getattr(self, name), f"setting {name}", RenderError)
        return self

    def with_(self, **changes) -> "TraceSettings":
        return replace(self, **changes).validated()

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def spec(cls, name: str) -> Field:
        return cls.FIELDS[name]

    @classmethod
    def type_of(cls, name: str) -> type:
        return {"bool": bool, "int": int, "float": float, "str": str}[cls.FIELDS[name].base]

    @classmethod
    def parse(cls, name: str, raw: str):
        """A setting's value from text (the benchmark's SETTING=VALUE): raises ValueError."""
        return cls.FIELDS[name].parse(raw)


def method_defaults(method: str) -> TraceSettings:
    """The settings a user gets when naming only the method."""
    return TraceSettings(method=method).validated()


def ground_truth() -> TraceSettings:
    """Plain sphere tracing with the class defaults: what every method's image is compared with at
    the same sample count (the converged image, below, is what the error is measured against)."""
    return TraceSettings(method=_methods.GROUND_TRUTH)


CONVERGED_SPP = 16


def converged() -> TraceSettings:
    """The converged image every method's error is measured against (with CONVERGED_SPP samples per
    pixel): sphere tracing to a hit threshold of 0.01 of the footprint, 4096 steps, 1024 shadow steps."""
    return TraceSettings(method=_methods.GROUND_TRUTH, max_steps=4096, hit_eps=0.01, shadow_max_steps=1024)
