"""GLSL sources from shaders/: #include with a depth guard, injected defines, and compile
errors mapped back to the file and line they came from (moderngl-window's ShaderSource idea).

Generated code is served as virtual files (e.g. "generated/map.glsl"); aliases let a pass
include "trace/method.glsl" and get the method's own file. Every source starts with the values
Python and the shaders share (addon/core/constants.py: SDF_FAR, SDF_LIGHT_SUN, ...), then the
caller's defines.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..core.constants import glsl_defines
from ..core.errors import ShaderCompileError

# FAST_SDF_SHADER_DIR points the loader at another copy of shaders/ (shader development)
SHADER_DIR = Path(os.environ.get("FAST_SDF_SHADER_DIR") or Path(__file__).resolve().parents[2] / "shaders")
VERSION_LINE = "#version 410 core"
MAX_INCLUDE_DEPTH = 8
SHARED_DEFINES = glsl_defines()
_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$')
# Mesa: "0:42(7): error: ..."; NVIDIA: "0(42) : error C1008: ..."; others: "ERROR: 0:42: ..."
_ERROR_PATTERNS = (
    re.compile(r"^\s*\d+:(\d+)\(\d+\):\s*(.*)$"),
    re.compile(r"^\s*\d+\((\d+)\)\s*:\s*(.*)$"),
    re.compile(r"^\s*(?:ERROR|WARNING):\s*\d+:(\d+):\s*(.*)$"),
)


@dataclass
class ShaderSource:
    """One stage's final text, with the origin (file, line) of every line."""
    text: str
    origins: list[tuple[str, int]] = field(default_factory=list)

    def origin(self, line: int) -> tuple[str, int]:
        if 1 <= line <= len(self.origins):
            return self.origins[line - 1]
        return ("<unknown>", line)


def _display_name(name: str) -> str:
    if name.startswith("custom:"):            # a custom node's code: the file (or text block) it came from
        return name[len("custom:"):]
    return name if name.startswith("generated/") else f"shaders/{name}"


def build_source(entry: str, defines: dict[str, object] | None = None,
                 virtual: dict[str, str] | None = None, aliases: dict[str, str] | None = None,
                 shader_dir: Path = SHADER_DIR) -> ShaderSource:
    virtual = virtual or {}
    aliases = aliases or {}
    lines: list[str] = [VERSION_LINE]
    origins: list[tuple[str, int]] = [("<version>", 1)]
    clash = sorted(SHARED_DEFINES.keys() & (defines or {}).keys())
    if clash:
        raise ValueError(f"{', '.join(clash)}: defined once, in addon/core/constants.py, not by a pass")
    for key, value in {**SHARED_DEFINES, **(defines or {})}.items():
        lines.append(f"#define {key} {int(value) if isinstance(value, bool) else value}")
        origins.append(("<defines>", len(lines)))

    def read(name: str) -> str:
        if name in virtual:
            return virtual[name]
        path = shader_dir / name
        try:
            return path.read_text(encoding="utf-8")
        except OSError:
            raise ShaderCompileError(f"{_display_name(name)}: shader file not found") from None

    def add(name: str, depth: int, stack: tuple[str, ...]):
        if depth > MAX_INCLUDE_DEPTH:
            raise ShaderCompileError(f"{_display_name(name)}: includes nested deeper than {MAX_INCLUDE_DEPTH} "
                                     f"({' -> '.join(stack)})")
        for number, line in enumerate(read(name).splitlines(), start=1):
            if line.strip().startswith("#version"):
                raise ShaderCompileError(f"{_display_name(name)}:{number}: #version is added by the loader; "
                                         f"remove it from the file")
            m = _INCLUDE.match(line)
            if m:
                target = aliases.get(m.group(1), m.group(1))
                if target in stack:
                    raise ShaderCompileError(f"{_display_name(name)}:{number}: include cycle through {target}")
                add(target, depth + 1, stack + (target,))
                continue
            lines.append(line)
            origins.append((_display_name(name), number))

    add(entry, 0, (entry,))
    return ShaderSource("\n".join(lines) + "\n", origins)


_DIRECTIVE = re.compile(r"^\s*#\s*(if|ifdef|ifndef|elif|else|endif)\b(.*)$")


_SHARED_INTS = {k: int(v) for k, v in SHARED_DEFINES.items() if v.lstrip("-").isdigit()}


def _eval_condition(expr: str, defines: dict) -> bool:
    """A GLSL preprocessor condition over integer defines (the pass's, then the shared ones every
    source starts with: SDF_HEAD_START_PAPER, ...): defined(), !, &&, ||, comparisons."""
    defines = {**_SHARED_INTS, **defines}
    expr = re.sub(r"defined\s*\(\s*(\w+)\s*\)", lambda m: "1" if m.group(1) in defines else "0", expr)
    expr = re.sub(r"\b[A-Za-z_]\w*\b", lambda m: str(int(defines.get(m.group(0), 0))), expr)
    expr = expr.replace("&&", " and ").replace("||", " or ").replace("!=", " __ne__ ")
    expr = re.sub(r"!(?!=)", " not ", expr).replace(" __ne__ ", "!=")
    return bool(eval(expr, {"__builtins__": {}}, {}))     # digits and operators only, by construction


def active_source(source: ShaderSource, defines: dict) -> str:
    """The lines the compiler sees after #if/#ifdef/#else: what a program actually contains."""
    out, stack = [], []          # stack of (taking, any_taken)
    for line in source.text.splitlines():
        m = _DIRECTIVE.match(line)
        if not m:
            if all(t for t, _ in stack):
                out.append(line)
            continue
        kind, rest = m.group(1), m.group(2).strip()
        parent = all(t for t, _ in stack)
        if kind in ("if", "ifdef", "ifndef"):
            cond = (_eval_condition(rest, defines) if kind == "if" else
                    (rest in defines) if kind == "ifdef" else rest not in defines)
            stack.append((parent and cond, cond))
        elif kind == "elif":
            taken, any_taken = stack.pop()
            cond = not any_taken and _eval_condition(rest, defines)
            stack.append((all(t for t, _ in stack) and cond, any_taken or cond))
        elif kind == "else":
            taken, any_taken = stack.pop()
            stack.append((all(t for t, _ in stack) and not any_taken, True))
        else:
            stack.pop()
    return "\n".join(out) + "\n"


def map_errors(log: str, source: ShaderSource, stage: str) -> tuple[str, list[str]]:
    """Rewrite a driver's compile log into 'shaders/FILE.glsl:LINE: message' lines."""
    out: list[str] = []
    for raw in log.splitlines():
        raw = raw.strip()
        if not raw or set(raw) <= {"="} or raw in ("GLSL Compiler failed", stage):
            continue
        for pat in _ERROR_PATTERNS:
            m = pat.match(raw)
            if m:
                file, line = source.origin(int(m.group(1)))
                out.append(f"{file}:{line}: {m.group(2).strip()}")
                break
    if not out:
        out = [f"{stage}: {line.strip()}" for line in log.splitlines() if line.strip()][:5]
    # errors before warnings: the first line must say why the compile failed
    out.sort(key=lambda line: 0 if "error" in line.lower() else 1)
    return out[0] if out else f"{stage}: compile failed", out


def compile_program(ctx, vertex: ShaderSource, fragment: ShaderSource):
    """Compile and link; a failure raises ShaderCompileError whose message is the first mapped error."""
    try:
        return ctx.program(vertex_shader=vertex.text, fragment_shader=fragment.text)
    except Exception as e:  # moderngl.Error carries the driver log
        log = str(e)
        stage, src = ("vertex_shader", vertex) if "vertex_shader\n" in log and "fragment_shader\n" not in log \
            else ("fragment_shader", fragment)
        first, all_lines = map_errors(log, src, stage)
        raise ShaderCompileError(first, all_lines) from None
