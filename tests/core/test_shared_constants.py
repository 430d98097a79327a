"""The values Python and the shaders share are written once, in addon/core/constants.py: no shader
spells one of them as a number, and every source starts with their #defines (no GL needed)."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from addon.core import codegen, constants
from addon.core.constants import (CONE_MARGIN, FAR, ITER_BUDGET, MAX_PREPASS_SHADOW_LIGHTS, NO_HIT_DEPTH, PIXEL_HALF_DIAGONAL,
                                  HeadStartMode, LightType, ListMode, MapVariant, TraceStatus)
from addon.core.scene import Scene
from addon.gpu.shaders import SHADER_DIR, build_source

SHADER_FILES = sorted(p for p in SHADER_DIR.rglob("*") if p.suffix in (".glsl", ".frag", ".vert"))

# what a shader must not spell out: the value, or a test against a bare id, of a shared constant
FORBIDDEN = {
    "FAR as a number": r"\b1e\+?(29|30)\b",
    "NO_HIT_DEPTH as a number": r"\b(1e\+?10|5e\+?9)\b",
    "the pixel's half diagonal as a number": r"\b0\.7071",
    "an unprefixed PI": r"\bPI\b",
    "a light type id as a number": r"\btype\s*[!=]=\s*\d|\.w\s*\+\s*0\.5\)\s*[!=]=\s*\d",
    "a trace status as a number": r"\bstatus\s*[!=]=\s*\d|Trace\([^;]*,\s*\d+\s*,\s*side\)|\?\s*\d\s*:\s*\d\s*,\s*side\)",
    "a map variant as a number": r"\buVariant\s*[!=]=\s*\d",
}


def _offences(text: str) -> list[str]:
    return [f"{what}: {line.strip()}" for line in text.splitlines()
            for what, pattern in FORBIDDEN.items() if re.search(pattern, line)]


def test_the_scan_finds_each_copy_it_is_for():
    # the lines these constants replaced: each must be caught, or the scan below proves nothing
    old = ["    t = 1e30;", "float zmin = 1e10;", "* 0.70710678 * 1.01;", "#define PI 3.14159265358979",
           "    if (type == 2) {", "return int(D(LIGHT_BASE + i * LIGHT_TEXELS).w + 0.5) == 0; }",
           "if (tr.status == 1) tr.t = projectHit(r, tr.t, tr.side, tr.steps);",
           "return Trace(t, steps, 2, side);", "return Trace(t, steps, (t > r.tmax) ? 0 : 2, side);",
           "bool skips = skipFrom < 1e29;", "    if (uVariant == 1) {"]
    assert [bool(_offences(line)) for line in old] == [True] * len(old)
    assert _offences("    t = SDF_FAR;\n    s.E = l2.rgb / (4.0 * SDF_PI * s.dist);") == []


@pytest.mark.parametrize("path", SHADER_FILES, ids=lambda p: str(p.relative_to(SHADER_DIR)))
def test_no_shader_spells_a_shared_constant(path: Path):
    assert _offences(path.read_text(encoding="utf-8")) == []


def test_generated_code_uses_the_names_too():
    gen = codegen.generate(Scene())
    assert all(_offences(text) == [] for text in gen.functions.values())


def _defines(text: str) -> dict[str, str]:
    return dict(m.groups() for m in re.finditer(r"^#define (SDF_\w+) (\S+)$", text, re.M))


def test_every_source_starts_with_the_shared_values():
    expected = {"SDF_FAR": FAR, "SDF_NO_HIT_DEPTH": NO_HIT_DEPTH, "SDF_PI": math.pi,
                "SDF_PIXEL_HALF_DIAGONAL": PIXEL_HALF_DIAGONAL, "SDF_CONE_MARGIN": CONE_MARGIN,
                "SDF_MAX_PREPASS_SHADOW_LIGHTS": MAX_PREPASS_SHADOW_LIGHTS, "SDF_ITER_BUDGET": ITER_BUDGET,
                **{f"SDF_LIGHT_{t.name}": int(t) for t in LightType},
                **{f"SDF_TRACE_{s.name}": int(s) for s in TraceStatus},
                **{f"SDF_HEAD_START_{m.name}": int(m) for m in HeadStartMode},
                **{f"SDF_VARIANT_{v.name}": int(v) for v in MapVariant}}
    for entry in ("passes/fullscreen.vert", "passes/probe.frag"):
        got = _defines(build_source(entry, {"CHECKER": 0}, virtual={"generated/map.glsl": ""}).text)
        assert got.keys() == expected.keys()
        for name, value in expected.items():
            # the literal reads back as exactly the Python value (ints as ints: they are compared with ==)
            parsed = int(got[name]) if isinstance(value, int) else float(got[name])
            assert type(parsed) is type(value) and parsed == value, name
    assert {t.name: int(t) for t in LightType} == {"SUN": 0, "POINT": 1, "SPOT": 2, "AREA": 3}  # packed files


def test_float_literals_are_glsl_floats():
    assert constants.glsl_literal(1e30) == "1e+30" and constants.glsl_literal(2.0) == "2.0"
    assert constants.glsl_literal(LightType.AREA) == "3" and constants.glsl_literal(True) == "1"
    with pytest.raises(ValueError):
        constants.glsl_literal(math.inf)


def test_a_pass_cannot_redefine_a_shared_value():
    with pytest.raises(ValueError, match="SDF_FAR"):
        build_source("passes/fullscreen.vert", {"SDF_FAR": 1.0})


def test_the_no_hit_threshold_is_the_frames():
    from addon.eval.metrics import NO_HIT, missed_surface
    from addon.gpu.frame import Frame, FrameStats
    depth = np.array([[1.0, np.float32(NO_HIT_DEPTH), np.nextafter(np.float32(NO_HIT), np.float32(0))]], np.float32)
    z = np.zeros_like(depth)
    frame = Frame(np.zeros((1, 3, 4), np.float32), depth, z, z, z, FrameStats("none", 3, 1, 1))
    assert frame.hit.tolist() == [[True, False, True]] == (depth < NO_HIT).tolist()
    assert missed_surface(depth, np.full_like(depth, np.float32(NO_HIT_DEPTH))).tolist() == [[True, False, True]]


def test_the_light_field_lists_name_lights_fields():
    from dataclasses import fields

    from addon.core.scene import LIGHT_COMMON, LIGHT_FIELDS, LIGHT_TYPES, Light
    names = {f.name for f in fields(Light)}
    assert tuple(LIGHT_FIELDS) == LIGHT_TYPES
    assert all(set(LIGHT_COMMON + f) <= names for f in LIGHT_FIELDS.values())


def test_the_prepass_shadow_ladder_has_a_rung_per_light_it_may_trace():
    """prepass.frag writes its shadow outputs out by hand (a location must be a literal) and lowres.glsl
    spells PER_PREPASS_SHADOW_LIGHT's ladder out: both must stop at MAX_PREPASS_SHADOW_LIGHTS, or a
    light beyond the last rung would be traced and never written (issue 27, item 7)."""
    from addon.gpu.methods import SHADOW_TARGETS
    frag = (SHADER_DIR / "passes" / "prepass.frag").read_text()
    outs = re.findall(r"#if PREPASS_SHADOW_LIGHTS > (\d+)\s*\nlayout\(location = (\d+)\) out vec4 outShadow(\d+);", frag)
    assert [(int(a), int(b), int(c)) for a, b, c in outs] == [(k, k + 2, k) for k in range(MAX_PREPASS_SHADOW_LIGHTS)]
    rungs = [int(n) for n in re.findall(r"#define SHADOW_LIGHTS_(\d+)\(X\)", (SHADER_DIR / "lib" / "lowres.glsl").read_text())]
    assert rungs == list(range(MAX_PREPASS_SHADOW_LIGHTS + 1))
    assert SHADOW_TARGETS == MAX_PREPASS_SHADOW_LIGHTS


def test_the_head_start_modes_are_one_enum_in_both_languages():
    """TraceSettings' head start names are HeadStartMode's, the pass defines its value, and the
    pre-pass tests the shared #define, not a bare number (issue 27, item 7)."""
    from addon.gpu import methods
    from addon.gpu.settings import HEAD_START_MODES, TraceSettings
    assert set(HEAD_START_MODES) == {m.name.lower() for m in HeadStartMode}
    for m in HeadStartMode:
        assert methods._prepass_defines(TraceSettings(head_start=m.name.lower()), {})["HEAD_START_MODE"] == int(m)
        assert constants.glsl_defines()[f"SDF_HEAD_START_{m.name}"] == str(int(m))
    frag = (SHADER_DIR / "passes" / "prepass.frag").read_text()
    assert "#if HEAD_START_MODE == SDF_HEAD_START_PAPER" in frag and not re.search(r"HEAD_START_MODE\s*==\s*\d", frag)


def test_the_map_variants_are_one_enum_in_both_languages():
    """The written program generates one function per MapVariant, named as it says, and the probe picks
    each by the shared #define of its value, in a branch that calls that function (issue 27, item 7)."""
    gen = codegen.generate(Scene())
    assert codegen.MAP_VARIANTS == tuple(v.function for v in MapVariant) == ("map", "mapMat", "mapPre")
    for v in MapVariant:
        assert gen.functions[v.function].split("(")[0].split()[-1] == v.function
        assert MapVariant.of(v.function) is v
        assert constants.glsl_defines()[f"SDF_VARIANT_{v.name}"] == str(int(v))
    with pytest.raises(ValueError, match="mapRay"):
        MapVariant.of("mapRay")
    frag = (SHADER_DIR / "passes" / "probe.frag").read_text()
    branches = dict(re.findall(r"uVariant == SDF_VARIANT_(\w+)\) \{\n[^\n]*?\b(map\w*)\(", frag))
    assert branches == {"MAP_MAT": "mapMat", "MAP_PRE": "mapPre"}
    assert "outValue = vec4(map(p)" in frag.split("} else {")[-1]       # and MAP otherwise


# each list mode's GLSL: what the generated functions of a mode call, and the lists' define it needs
LIST_CALLS = {"rangeT": "LISTS_TILES", "rangeC": "LISTS_CELLS", "cellsAt": "LISTS_CELLS", "rangeCB": "BOTH",
              "gRayCells": "BOTH"}


@pytest.mark.parametrize("ray", list(ListMode), ids=lambda m: m.name)
@pytest.mark.parametrize("sec", [ListMode.ALL, ListMode.CELL], ids=lambda m: m.name)
def test_the_list_modes_are_one_enum_in_both_languages(ray, sec):
    """An instanced program's shape functions for a mode end in its letter and call the lists' GLSL
    the mode reads, and list_defines() (the renderer's LISTS_TILES and LISTS_CELLS) compiles in just
    that GLSL: every call of the generated code is defined in the preprocessed source, and a mode that
    reads no list leaves the lists' GLSL out (issue 27, item 7)."""
    from addon.core import instanced
    from addon.core.scene import make_node
    from addon.gpu.shaders import active_source
    scene = Scene(objects=(make_node("u", "smooth_union", {"k": 0.1}, children=[
        make_node("a", "sphere"), make_node("b", "box", location=(1.0, 0.0, 0.0))]), make_node("c", "torus")))
    gen = instanced.generate(scene)
    code = gen.source(("map", "mapMat", "mapPre"), ray, sec)
    called = {name for name in LIST_CALLS if re.search(rf"\b{name}\b", code)}
    assert ("rangeT" in called) == (ray.reads_tiles or sec.reads_tiles)
    assert ("cellsAt" in called) == (ray.reads_cells or sec.reads_cells)
    assert ("gRayCells" in called) == (ray is ListMode.TILE_THEN_CELL)
    # the blend (frameless: its code differs by mode) has a function per mode its roots trace with
    blend = next(i for i, d in enumerate(gen.shape_set.defs) if d.members)
    functions = set(re.findall(r"^(?:float|SdfM) (s\d+[FMP]\w*)\(", code, re.M))
    assert {f"s{blend}F{ray}", f"s{blend}F{sec}"} <= functions
    defines = {**gen.defines, **constants.list_defines(ray, sec), "DATA_UBO": 0, "COUNT_PRIMITIVES": 0,
               "PRELOAD_NODES": 0, "CULL": 0, "CULL_TILE": 8, "ITER_GUARD": 0, "RAY_CELLS_AFTER": 4096}
    text = active_source(build_source("passes/probe.frag", defines, virtual={"generated/map.glsl": code}), defines)
    for name in LIST_CALLS:
        defined = re.search(rf"\b(?:ivec2|void|bool) {name}\b", text) is not None
        needed = LIST_CALLS[name]
        on = (defines["LISTS_TILES"] and defines["LISTS_CELLS"]) if needed == "BOTH" else defines[needed]
        assert defined == bool(on), name
        if name in called:
            assert defined, f"{ray!r}/{sec!r} calls {name}, which its defines leave out"
