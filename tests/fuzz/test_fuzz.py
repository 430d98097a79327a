"""Property-based fuzzing of presets and node trees: every input either renders without NaN or
fails with one clean error (PresetError), never another exception, a crash or a hang."""
import json

import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st

from addon.core import catalog, preset
from addon.core.errors import SceneError, SDFError
from addon.core.scene import RenderSettings, Scene, make_node
from addon.gpu.settings import method_defaults

SIZE = (24, 16)
BASE = json.loads(preset.resolve("primitives").read_text())

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6))
json_leaf = st.one_of(st.none(), st.booleans(), numbers, st.text(max_size=6))
json_value = st.recursive(json_leaf, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                            st.dictionaries(st.text(max_size=8), inner, max_size=4)),
                          max_leaves=12)


@st.composite
def mutated_preset(draw):
    """The built-in preset with random keys replaced, removed or added, anywhere in it."""
    data = json.loads(json.dumps(BASE))
    for _ in range(draw(st.integers(1, 4))):
        path = []
        node = data
        while isinstance(node, (dict, list)) and node and draw(st.booleans()):
            key = draw(st.sampled_from(sorted(node) if isinstance(node, dict) else list(range(len(node)))))
            path.append((node, key))
            node = node[key]
        if not path:
            data[draw(st.text(max_size=6))] = draw(json_value)
            continue
        parent, key = path[-1]
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "replace":
            parent[key] = draw(json_value)
        elif action == "delete":
            del parent[key]
        elif isinstance(parent, dict):
            parent[draw(st.text(max_size=6))] = draw(json_value)
    return data


@settings(max_examples=300, deadline=None)
@given(data=mutated_preset())
def test_any_preset_loads_or_fails_cleanly(data):
    text = json.dumps(data, allow_nan=True)
    try:
        scene = preset.loads(text, "fuzz.json")
    except SDFError as e:
        assert str(e).startswith("fuzz.json") and "\n" not in str(e)
        return
    # what loads must write back and load again unchanged
    assert preset.from_dict(json.loads(preset.dumps(scene)), "again") == scene


@settings(max_examples=150, deadline=None)
@given(text=st.text(max_size=80))
def test_any_text_loads_or_fails_cleanly(text):
    try:
        preset.loads(text, "junk.json")
    except SDFError as e:
        assert "junk.json" in str(e)


def _param_value(p, draw):
    if p.size == 0:
        return p.default              # (a file the node reads: its default)
    lo = p.min if p.min is not None else -1e3
    hi = p.max if p.max is not None else 1e3
    if p.type == "bool":
        return draw(st.booleans())
    if p.type == "bvec3":
        return tuple(draw(st.booleans()) for _ in range(3))
    if p.type in ("int", "ivec3"):
        pick = lambda: draw(st.one_of(st.just(int(lo)), st.just(int(min(hi, 64))), st.integers(int(lo), int(min(hi, 64)))))
        return pick() if p.type == "int" else tuple(pick() for _ in range(3))
    scale = min(hi, 3.0)
    pick = lambda: draw(st.one_of(st.just(float(lo)), st.just(float(scale)),
                                  st.floats(float(lo), float(scale), allow_nan=False)))
    return pick() if p.type == "float" else tuple(pick() for _ in range(3))


@st.composite
def node_tree(draw, depth=0):
    cheap = [k for k in catalog.kinds() if k.name != "terrain"]
    kind = draw(st.sampled_from(cheap if depth < 3 else catalog.kinds(catalog.PRIMITIVE)))
    if kind.name == "terrain":
        kind = catalog.get("sphere")
    params = {p.name: _param_value(p, draw) for p in kind.params}
    loc = tuple(draw(st.floats(-2, 2)) for _ in range(3))
    rot = tuple(draw(st.floats(-3.2, 3.2)) for _ in range(3))
    scale = tuple(draw(st.sampled_from([1.0, 0.5, 2.0, 0.01, -1.0, 0.0, 100.0])) for _ in range(3))
    children = []
    if kind.category != catalog.PRIMITIVE:
        children = [draw(node_tree(depth + 1)) for _ in range(draw(st.integers(0, 3)))]
    return make_node(f"n{depth}_{draw(st.integers(0, 10**6))}", kind.name, params, location=loc,
                     rotation_euler=rot, scale=scale, children=children)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                  HealthCheck.too_slow])
@given(tree=node_tree(), method=st.sampled_from(["sphere", "skipping", "enhanced", "relaxed", "ipr"]))
def test_any_node_tree_renders_without_nan(renderer, tree, method):
    scene = Scene(objects=(tree,), render=RenderSettings(resolution=SIZE, shadows=True))
    try:
        frame = renderer.render(scene, method_defaults(method).with_(max_steps=256, prepass_max_steps=128,
                                                                     shadow_max_steps=64), size=SIZE)
    except SceneError as e:
        # a frame stretched past flatten.MAX_SCALE_RATIO (0.01 against 100 on two axes), or a warp
        # steeper than its kind's max_slope, is refused by name
        assert "\n" not in str(e) and str(e).startswith("object '"), str(e)
        return
    assert np.isfinite(frame.rgba).all()
    assert frame.stats.nan_pixels == 0
    assert np.isfinite(frame.depth).all()
    assert frame.steps.max() <= 2 * 256 + 8          # bounded, whatever the field (a restart doubles it)
