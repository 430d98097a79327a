"""The tracing methods are one catalog (gpu/methods.CATALOG), as node kinds are: the settings'
choices, Blender's menu, the plots' colours, the stress suite and the command line derive from it,
and each entry's `reads` is what its pass graph actually reads (no GL: the graph's defines,
uniforms, aliases, sizes and its per-scene preparation, evaluated for changed settings)."""
from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import pytest

from addon.core import codegen
from addon.core.camera import view_plane
from addon.core.scene import Camera, Scene, make_node
from addon.gpu import methods
from addon.gpu.passes import FrameInfo
from addon.gpu.settings import BENCH_ONLY_METHODS, METHODS, TraceSettings, method_defaults

ROOT = Path(__file__).resolve().parents[2] / "addon"
SCENE_DEFINES = {"SHADOWS": 1, "NUM_LIGHTS": 2}
_SCENE = Scene(camera=Camera(location=(0, -6, 1)), objects=(
    make_node("a", "sphere", {"radius": 1.0}),
    make_node("cut", "subtraction", children=[make_node("b", "box", {"size": (1, 1, 1)}, location=(3, 0, 0)),
                                              make_node("c", "sphere", {"radius": 0.4}, location=(3, 0, 0))])))
_GEN = codegen.generate(_SCENE)


def _plain(v):
    return tuple(map(float, v)) if hasattr(v, "__len__") and not isinstance(v, str) else v


def footprint(s: TraceSettings) -> tuple:
    """Everything of the settings a method's pass graph hands the GPU, and its preparation."""
    method = methods.get(s.method, s)
    info = FrameInfo(64, 36, view_plane(_SCENE.camera, 64, 36), SCENE_DEFINES)
    out = []
    for p in method.passes:
        out.append((p.name, p.enabled(s), sorted(p.defines(s, SCENE_DEFINES).items()), sorted(p.aliases(s).items()),
                    sorted((k, _plain(v)) for k, v in p.uniforms(s, info).items()),
                    tuple(o.divisor(s) for o in p.outputs), tuple(p.input_bindings(s))))
    prepared = method.prepare(_SCENE, _GEN, s) if method.prepare else None
    return tuple(out), sorted(prepared.items()) if prepared else None


def _another(name: str, value):
    spec = TraceSettings.spec(name)
    if spec.choices:
        return next(c for c in spec.choices if c != value)
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1 if spec.max is None or value + 1 <= spec.max else value - 1
    hi = spec.max if spec.max is not None else 2 * value + 1
    return value + 0.25 * (hi - value) if hi > value else value - 0.25 * (value - (spec.min or 0.0))


# the states reads switch between: every value that any setting's `applies` names (a head start's
# two modes), for every method (one that does not read the switch must read the same in both)
SWITCHES = list(dict.fromkeys((fd.applies.name, v) for fd in TraceSettings.FIELDS.values() if fd.applies
                              for v in fd.applies.values))
STATES = [(e.name, {k: v}) for e in methods.CATALOG for k, v in SWITCHES]
_CHANGED = {}


def changed_settings(method: str, state: dict) -> set[str]:
    """The settings (all but the method) whose change changes what the method's graph hands the GPU."""
    key = (method, tuple(sorted(state.items())))
    if key not in _CHANGED:
        base = dataclasses.replace(method_defaults(method), **state)
        _CHANGED[key] = {name for name in TraceSettings.field_names() if name != "method" and name not in state
                         and footprint(dataclasses.replace(base, **{name: _another(name, getattr(base, name))}))
                         != footprint(base)}
    return _CHANGED[key]


def _everyones() -> set[str]:
    """What every method reads (the hit threshold, the step limit, the cull pass's switch ...)."""
    return set.intersection(*(changed_settings(m, st) for m, st in STATES))


@pytest.mark.parametrize("method,state", STATES, ids=[f"{m}-{'-'.join(map(str, s.values())) or 'default'}"
                                                       for m, s in STATES])
def test_a_method_reads_exactly_the_settings_its_entry_names(method, state):
    """Beyond what every method reads, a setting changes what a method's graph hands the GPU exactly
    when the method's entry names it and the setting applies (its `applies`: the head start's mode)."""
    base = dataclasses.replace(method_defaults(method), **state)
    reads = set(methods.entry(method).reads_for(base)) - set(state)
    everyones = _everyones()
    assert not everyones & methods.SPECIFIC, everyones
    changed = changed_settings(method, state) - everyones
    assert changed == reads, (sorted(changed - reads), sorted(reads - changed))


def test_every_consumer_takes_the_methods_from_the_catalog():
    from addon.studies import plots, stress
    offered = tuple(e.name for e in methods.CATALOG if e.offered)
    assert METHODS == offered and set(BENCH_ONLY_METHODS) == {e.name for e in methods.CATALOG} - set(offered)
    assert TraceSettings.spec("method").choices == offered + BENCH_ONLY_METHODS
    assert set(plots.METHOD_COLOURS) == {e.name for e in methods.CATALOG}
    assert stress.STRESS_METHODS[:len(offered)] == offered
    assert methods.entry(methods.DEFAULT).role is methods.Role.SHIPPED
    assert methods.entry(methods.GROUND_TRUTH).role is methods.Role.GROUND_TRUTH
    assert TraceSettings().method == methods.GROUND_TRUTH
    for e in methods.CATALOG:
        assert e.build(None).name == e.name and set(e.reads) <= set(TraceSettings.field_names())
    with pytest.raises(Exception, match="unknown method 'nope'"):
        methods.entry("nope")


def test_the_panel_shows_a_head_starts_knobs_only_for_the_mode_that_reads_them():
    skipping = methods.entry("skipping")
    paper = skipping.reads_for(method_defaults("skipping").with_(head_start="paper"))
    conservative = skipping.reads_for(method_defaults("skipping").with_(head_start="conservative"))
    assert {"scale_factor", "early_eps"} <= set(paper) and not {"scale_factor", "early_eps"} & set(conservative)
    assert "cone_eps" in conservative and "cone_eps" not in paper
    assert methods.entry("sphere").reads_for(method_defaults("sphere")) == ()


# ---- no method is recognised by its name outside the catalog -----------------------------------

def method_name_comparisons(source: str, names: set[str]) -> list[tuple[int, str]]:
    """(line, comparison) for each ==, !=, in, not in between a method name (a string, or a tuple,
    list or set holding one) and an expression that mentions `method` (a variable, an attribute or
    a key: `s.method`, `method`, `cfg.method`, `row["method"]`) or a variable `name`."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if not isinstance(node, ast.Compare):
            continue
        sides = [node.left, *node.comparators]
        strings = set()
        for side in sides:
            if isinstance(side, ast.Constant) and isinstance(side.value, str):
                strings.add(side.value)
            elif isinstance(side, (ast.Tuple, ast.List, ast.Set)):
                strings |= {e.value for e in side.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)}
        if not strings & names:
            continue
        for side in sides:
            mentions = any((isinstance(x, ast.Name) and x.id in ("method", "name"))
                           or (isinstance(x, ast.Attribute) and x.attr == "method")
                           or (isinstance(x, ast.Subscript) and isinstance(x.slice, ast.Constant)
                               and x.slice.value == "method") for x in ast.walk(side))
            if mentions:
                out.append((node.lineno, ast.unparse(node)))
                break
    return out


def test_no_method_name_is_compared_outside_the_catalog():
    """What a method does is its entry's (role, reads, pass graph), never `if s.method == "skipping"`:
    in everything but the catalog and the studies (addon/studies), whose measurements choose the
    methods they compare by name ("skipping against sphere")."""
    names = {e.name for e in methods.CATALOG}
    found = [f"{path.relative_to(ROOT.parent)}:{line}: {text}" for path in sorted(ROOT.rglob("*.py"))
             if path != ROOT / "gpu" / "methods.py" and ROOT / "studies" not in path.parents
             for line, text in method_name_comparisons(path.read_text(), names)]
    assert not found, "declare it on the method's catalog entry instead:\n" + "\n".join(found)


@pytest.mark.parametrize("code", ['s.method == "skipping"', 'name == "sphere"', 'cfg.method in ("oracle", "ipr")',
                                  'settings.method != "relaxed"', 'r["method"] == "skipping"'])
def test_the_method_check_catches_what_it_replaced(code):
    assert method_name_comparisons(code, {e.name for e in methods.CATALOG})


@pytest.mark.parametrize("code", ['r["label"] == "sphere"', 'kind == "sphere"', 's.method == "cone"'])
def test_the_method_check_passes_what_names_no_method(code):
    assert not method_name_comparisons(code, {e.name for e in methods.CATALOG})
