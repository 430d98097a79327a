"""Tracer settings: one typed dataclass for every method's parameters, validated once."""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

from ..core.errors import RenderError

METHODS = ("sphere", "enhanced", "relaxed", "ipr", "skipping")
BENCH_ONLY_METHODS = ("oracle",)


@dataclass(frozen=True)
class TraceSettings:
    method: str = "sphere"
    max_steps: int = 1024            # primary-ray step limit
    hit_eps: float = 0.05            # hit threshold as a fraction of the pixel footprint
    shadow_max_steps: int = 256
    shadow_hardness_max: float = 1e4
    ao_distance: float = 0.5         # metres the ambient occlusion looks out along the normal
    tile_size: int = 1024            # largest square drawn by one call (GPU watchdogs)

    def validated(self) -> "TraceSettings":
        if self.method not in METHODS + BENCH_ONLY_METHODS:
            raise RenderError(f"unknown method '{self.method}' (choose from {', '.join(METHODS)})")
        _range(self, "max_steps", 1, 1_000_000)
        _range(self, "hit_eps", 1e-6, 100.0)
        _range(self, "shadow_max_steps", 1, 1_000_000)
        _range(self, "tile_size", 16, 1 << 15)
        _range(self, "ao_distance", 1e-4, 1e4)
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
    return TraceSettings(method=method).validated()


def ground_truth() -> TraceSettings:
    """The converged reference: tight threshold, high step limit."""
    return TraceSettings(method="sphere", max_steps=1024, hit_eps=0.05)
