"""Render passes with declared inputs and outputs, and methods as checked graphs of passes.

A pass names the textures it reads (inputs) and writes (outputs, with their channel
count and size relative to the frame), the shader it runs, and the defines, include
aliases and uniforms it derives from the settings. A method is a list of passes; the
graph is checked when built: every input must be written by an earlier pass.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, NamedTuple

from ..core.errors import RenderError

if TYPE_CHECKING:          # the settings name the methods (methods.CATALOG): no import at run time
    from .settings import TraceSettings


@dataclass(frozen=True)
class FrameInfo:
    """What passes may derive uniforms from: the frame's size and the camera's view plane."""
    width: int
    height: int
    viewplane: object                  # core.camera.ViewPlane
    scene_defines: dict = field(default_factory=dict)

    @property
    def pixel_size(self) -> float:
        """One pixel's width at unit distance (PERSP) or in metres (ORTHO)."""
        return self.viewplane.width / self.width


@dataclass(frozen=True)
class Output:
    name: str
    components: int = 4
    # the pass's size: frame size divided by this factor (rounded up), from the settings
    divisor: Callable[[TraceSettings], int] = lambda s: 1
    dtype: str = "f4"                  # moderngl texture type: "f4" (float), "u4" (unsigned int)


@dataclass(frozen=True)
class Pass:
    name: str
    fragment: str                                   # shader file under shaders/
    inputs: tuple[str, ...] = ()
    outputs: tuple[Output, ...] = ()
    defines: Callable[[TraceSettings, dict], dict] = lambda s, scene_defines: {}
    aliases: Callable[[TraceSettings], dict] = lambda s: {}
    uniforms: Callable[[TraceSettings, FrameInfo], dict] = lambda s, info: {}
    map_variants: tuple[str, ...] = ("map", "mapMat")
    # passes a method only runs for some settings (the pyramid's levels)
    enabled: Callable[[TraceSettings], bool] = lambda s: True
    # which inputs the pass binds for the settings (the finest level of the pyramid)
    input_filter: Callable[[TraceSettings, str], bool] = lambda s, name: True
    # each invocation's rays stay in one screen tile of an instanced program's lists (core/lists.py):
    # the full-resolution pass and the skipping pre-pass, whose texels divide a tile
    tiles: bool = False

    def input_bindings(self, settings: TraceSettings) -> list[tuple[str, str]]:
        """(texture, sampler uniform) pairs: an input is a name, or a (name, uniform) pair."""
        out = []
        for i in self.inputs:
            name, uniform = (i, None) if isinstance(i, str) else i
            if self.input_filter(settings, name):
                out.append((name, uniform or "u" + "".join(part.title() for part in name.split("_"))))
        return out

    def divisor(self, settings: TraceSettings) -> int:
        divs = {o.divisor(settings) for o in self.outputs}
        if len(divs) != 1:
            raise RenderError(f"pass {self.name}: outputs of different sizes")
        return divs.pop()


class Counter(NamedTuple):
    """A channel of a pass before the full one that counts per texel: SDF evaluations of the
    primary or the shadow rays ("primary", "shadow"), or primitive evaluations ("primitives")."""
    texture: str
    channel: int
    counts: str


@dataclass(frozen=True)
class Method:
    name: str
    passes: tuple[Pass, ...]
    description: str = ""
    final: str = "main"                             # the pass whose outputs are the frame
    external_inputs: tuple[str, ...] = ()           # textures the caller provides (the oracle's)
    # what the earlier passes count (the frame's prepass steps and primitive evaluations)
    counters: tuple[Counter, ...] = ()
    # before the data are packed: (scene, generated code, settings) -> per-node inflation (skipping)
    prepare: Callable | None = None

    def check(self) -> "Method":
        written: set[str] = set(self.external_inputs)
        for p in self.passes:
            for i in p.inputs:
                i = i if isinstance(i, str) else i[0]
                if i not in written:
                    raise RenderError(f"method {self.name}: pass {p.name} reads '{i}', which no earlier pass writes")
            for o in p.outputs:
                if o.name in written:
                    raise RenderError(f"method {self.name}: '{o.name}' is written twice")
                written.add(o.name)
        if not any(p.name == self.final for p in self.passes):
            raise RenderError(f"method {self.name}: no final pass '{self.final}'")
        for c in self.counters:
            if c.texture not in written or c.counts not in ("primary", "shadow", "primitives"):
                raise RenderError(f"method {self.name}: counter {c} reads no target or counts nothing known")
        return self
