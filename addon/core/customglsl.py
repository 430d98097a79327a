"""A custom GLSL distance function (issue 26, item 3): an expert's `float sdf(vec3 p, ...)` from a
.glsl file or a Blender text block, compiled into the scene's program.

The function's float and vec3 parameters after `p` are its named values: they take the node's value
slots in order (floats f0..f7, vectors v0..v3), so the panel shows them under their own names, a preset
names them so, and animating one is a data edit (nothing compiles). A comment after a parameter gives
its default: `float radius /* 0.5 */`, `vec3 size /* 0.8 0.8 0.8 */`. The code is served to the shader
loader as its own file (`custom:PATH`), so a compile error reads `PATH:LINE: message`.

What it may not do: preprocessor directives (the loader's #include is the only way GLSL reaches a
file, and #extension or #define would change the program around it), declare uniforms, buffers,
layouts or inputs, discard, or write built-ins. No Python runs; GLSL has no other way to the files.
"""
from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass
from pathlib import Path

from .errors import SDFError
from .held import MEMORY, Bounded, file_version, memory_label, memory_name

MAX_FLOATS = 8
MAX_VECTORS = 4
FLOAT_SLOTS = tuple(f"f{i}" for i in range(MAX_FLOATS))
VECTOR_SLOTS = tuple(f"v{i}" for i in range(MAX_VECTORS))
MAX_SOURCE = 64 * 1024            # characters
VIRTUAL = "custom:"               # the shader loader's name for a custom node's code

_SIGNATURE = re.compile(r"\bfloat\s+sdf\s*\(([^)]*)\)\s*\{")
_PARAM = re.compile(r"^\s*(?:in\s+|const\s+)*(float|vec3)\s+([A-Za-z_]\w*)\s*$")
# (comments are removed before these are looked for: a word in a comment is harmless)
_FORBIDDEN = (
    (re.compile(r"^\s*#", re.M), "a preprocessor directive (#include, #define, #extension, ...)"),
    (re.compile(r"\b(uniform|buffer|layout|attribute|varying|discard|subroutine|shared)\b"), "'{0}'"),
    (re.compile(r"\b(gl_\w+)\b"), "the built-in '{0}'"),
    (re.compile(r"^\s*(in|out)\s+\w+\s+\w+\s*;", re.M), "a shader input or output ('{0}')"),
)


@dataclass(frozen=True)
class CustomFunction:
    """A parsed custom function: its code, where it came from, and its named values' slots."""
    source: str
    where: str                    # the file (or text block) errors name
    floats: tuple[str, ...]       # the user's names of the float values, in slot order
    vectors: tuple[str, ...]      # and of the vec3 values
    digest: str                   # of the code: the GLSL names of this function
    order: tuple[str, ...] = ()   # the slots, in the order of the function's parameters after p
    defaults: tuple = ()          # (slot, value) a parameter's comment gives: `float r /* 0.5 */`

    @property
    def aliases(self) -> dict[str, str]:
        """user's name -> slot."""
        return {**dict(zip(self.floats, FLOAT_SLOTS)), **dict(zip(self.vectors, VECTOR_SLOTS))}

    def glsl_name(self) -> str:
        return f"customSdf_{self.digest}"

    def renamed_source(self) -> str:
        """The code with `sdf` renamed to this function's own name (line for line, so a compile error
        names the user's line)."""
        return re.sub(r"\bsdf\b", self.glsl_name(), self.source)


def _strip_comments(text: str) -> str:
    """The code with comments blanked out (each character a space, line breaks kept): every position
    is the same as in the text."""
    text = re.sub(r"/\*.*?\*/", lambda m: re.sub(r"[^\n]", " ", m.group(0)), text, flags=re.S)
    return re.sub(r"//[^\n]*", lambda m: " " * len(m.group(0)), text)


_DEFAULT = re.compile(r"/\*\s*([-+0-9.eE\s]+?)\s*\*/")


def parse(text: str, where: str) -> CustomFunction:
    """The custom function of a source text, or one SDFError naming `where` and the line."""
    if len(text) > MAX_SOURCE:
        raise SDFError(f"{where}: {len(text)} characters, more than a custom node takes ({MAX_SOURCE})")
    code = _strip_comments(text)
    for pattern, what in _FORBIDDEN:
        m = pattern.search(code)
        if m:
            line = code.count("\n", 0, m.start()) + 1
            word = m.group(1) if m.groups() else m.group(0).strip()
            raise SDFError(f"{where}:{line}: a custom node's code may not use {what.format(word)}; "
                           f"it is one function of the point, its values passed as parameters")
    sigs = list(_SIGNATURE.finditer(code))
    if not sigs:
        raise SDFError(f"{where}: no 'float sdf(vec3 p, ...) {{' function (the node's distance)")
    if len(sigs) > 1:
        line = code.count("\n", 0, sigs[1].start()) + 1
        raise SDFError(f"{where}:{line}: a second 'sdf' function; write one, with helpers of other names")
    sig = sigs[0]
    line = code.count("\n", 0, sig.start()) + 1
    args, raws, at = [], [], sig.start(1)
    if sig.group(1).strip():
        for a in sig.group(1).split(","):
            args.append(a)
            raws.append(text[at:at + len(a)])               # (the same span, with its comments)
            at += len(a) + 1
    parsed = []
    for a, raw in zip(args, raws):
        m = _PARAM.match(a)
        if not m:
            raise SDFError(f"{where}:{line}: parameter '{a.strip()}': sdf takes 'vec3 p' then float or vec3 "
                           f"values")
        d = _DEFAULT.search(raw)
        parsed.append((m.group(1), m.group(2), d.group(1).split() if d else None))
    if not parsed or parsed[0][0] != "vec3":
        raise SDFError(f"{where}:{line}: sdf's first parameter is the point, 'vec3 p'")
    values = parsed[1:]
    floats = tuple(n for t, n, _ in values if t == "float")
    vectors = tuple(n for t, n, _ in values if t == "vec3")
    names = [n for _, n, _ in values]
    if len(set(names)) != len(names):
        raise SDFError(f"{where}:{line}: two of sdf's parameters share a name")
    if len(floats) > MAX_FLOATS or len(vectors) > MAX_VECTORS:
        raise SDFError(f"{where}:{line}: sdf takes at most {MAX_FLOATS} float and {MAX_VECTORS} vec3 values "
                       f"(it has {len(floats)} and {len(vectors)})")
    clash = sorted(set(names) & set(FLOAT_SLOTS + VECTOR_SLOTS + RESERVED))
    if clash:
        raise SDFError(f"{where}:{line}: parameter '{clash[0]}' is a name the node itself uses; rename it")
    slots, defaults, fi, vi = [], [], 0, 0
    for t, n, d in values:
        if t == "float":
            slots.append(FLOAT_SLOTS[fi])
            fi += 1
        else:
            slots.append(VECTOR_SLOTS[vi])
            vi += 1
        if d is not None:
            try:
                nums = [float(x) for x in d]
            except ValueError:
                nums = []
            want = 1 if t == "float" else 3
            if len(nums) == 1 and want == 3:
                nums = nums * 3
            if len(nums) != want or not all(math.isfinite(x) and abs(x) < 3.4e38 for x in nums):
                raise SDFError(f"{where}:{line}: '{n}''s default '/* {' '.join(d)} */' is not {want} number"
                               f"{'s' if want > 1 else ''}")
            defaults.append((slots[-1], nums[0] if want == 1 else tuple(nums)))
    return CustomFunction(text, where, floats, vectors, hashlib.sha1(text.encode()).hexdigest()[:12], tuple(slots),
                          tuple(defaults))


RESERVED = ("file", "lipschitz", "extent")     # the node's own parameters


# ---- sources: files (cached per version) and code held in memory ---------------------------------

_MEMORY = Bounded(64)             # memory name -> code: Blender text blocks'
_FILES = Bounded(64)              # file version -> CustomFunction


def remember_code(label: str, text: str) -> str:
    """Code held in memory (a Blender text block's) under a name for a node's `file`:
    `memory:LABEL:HASH`, so an edit is a new name and the same code the same name."""
    key = memory_name(label, text.encode())
    if key not in _MEMORY:
        _MEMORY.put(key, text)
    return key


def remembered_code(file: str) -> str | None:
    return _MEMORY.get(file)


def function_of(file: str) -> CustomFunction:
    """The parsed function a node's file names (a .glsl file or code held in memory)."""
    if file.startswith(MEMORY):
        text = _MEMORY.get(file)
        label = memory_label(file)
        if text is None:
            raise SDFError(f"text '{label}': its code is not in memory any more; read the scene again")
        return parse(text, label)
    path = Path(file)
    if not path.is_file():
        raise SDFError(f"{path}: no such file (a custom node reads a .glsl file with 'float sdf(vec3 p, ...)')")
    def read():
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise SDFError(f"{path}: not readable as UTF-8 text ({e})") from None
        return parse(text, str(path))
    return _FILES.get_or_make(file_version(path), read)


LIB = "generated/custom.glsl"     # the custom kind's lib: the scene's functions and their dispatcher


def virtual_files(functions) -> dict[str, str]:
    """The shader loader's files for the scene's custom functions: each one's own (named after where
    it came from, for its errors), and LIB, which includes them and dispatches every custom node to
    its own by the node's index (a literal per node in the data: on a GPU the lanes agree; llvmpipe
    runs the branches of a scene's distinct functions masked, so each costs every custom node)."""
    functions = list(functions)
    out = {f"{VIRTUAL}{fn.where}": fn.renamed_source() for fn in functions}
    args = ", ".join([f"float {s}" for s in FLOAT_SLOTS] + [f"vec3 {s}" for s in VECTOR_SLOTS])
    lines = [f'#include "{VIRTUAL}{fn.where}"' for fn in functions]
    lines += [f"float sdCustom(float id, vec3 p, {args}) {{", "    int i = int(id);"]
    for n, fn in enumerate(functions):
        call = ", ".join(("p",) + fn.order)
        test = f"if (i == {n}) " if len(functions) > 1 else ""      # (one function: no branch)
        lines.append(f"    {test}return {fn.glsl_name()}({call});")
    lines += ["    return SDF_FAR;", "}"]
    out[LIB] = "\n".join(lines) + "\n"
    return out
