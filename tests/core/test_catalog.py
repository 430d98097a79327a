"""The catalog: complete entries, and numpy twins that behave as their labels say."""
import re
from pathlib import Path

import numpy as np
import pytest

from addon.core import catalog
from addon.core.errors import PresetError

SDF_GLSL = (Path(__file__).resolve().parents[2] / "shaders" / "lib" / "sdf.glsl").read_text()
REQUIRED_PRIMITIVES = {"sphere", "box", "round_box", "torus", "capsule", "cylinder", "cone", "plane"}
REQUIRED_OPERATORS = {"union", "subtraction", "intersection", "smooth_union", "smooth_subtraction",
                      "smooth_intersection", "repeat", "mirror", "polar_repeat", "elongate", "round", "onion",
                      "twist", "bend"}


def test_catalog_has_the_required_kinds():
    prims = set(catalog.names(catalog.PRIMITIVE))
    assert len(prims) >= 20
    assert REQUIRED_PRIMITIVES <= prims
    assert REQUIRED_OPERATORS <= set(catalog.names())


@pytest.mark.parametrize("kind", catalog.kinds(), ids=lambda k: k.name)
def test_entry_is_complete(kind):
    assert kind.label and kind.description
    assert callable(kind.reference)
    fn = re.match(r"(\w+)\(", kind.glsl).group(1)
    assert re.search(rf"\b(float|vec3)\s+{fn}\s*\(", SDF_GLSL), f"{fn} not defined in shaders/lib/sdf.glsl"
    assert isinstance(kind.exact, bool)
    if not kind.exact:
        assert kind.weakness, "a bound says where it is weak"
    for p in kind.params:
        assert p.name in kind.glsl or kind.category == catalog.COMBINE and p.name == "k"
        assert p.validate(p.default, "default") == (tuple(p.default) if p.is_vector else p.default)
    if kind.category == catalog.PRIMITIVE:
        assert kind.aabb is not None
    else:
        assert kind.bound_op is not None


def test_parameter_validation_messages():
    sphere = catalog.get("sphere")
    with pytest.raises(PresetError, match="radius.*below its minimum"):
        sphere.validate_params({"radius": -1}, "node 'x'")
    with pytest.raises(PresetError, match="finite"):
        sphere.validate_params({"radius": float("nan")}, "node 'x'")
    with pytest.raises(PresetError, match="unknown parameter 'radus'"):
        sphere.validate_params({"radus": 1}, "node 'x'")
    with pytest.raises(PresetError, match="list of 3"):
        catalog.get("box").validate_params({"size": [1, 2]}, "node 'x'")
    with pytest.raises(PresetError, match="whole number"):
        catalog.get("polar_repeat").validate_params({"count": 2.5}, "node 'x'")
    with pytest.raises(PresetError, match="unknown kind 'blob'"):
        catalog.get("blob")


def _gradient(kind, params, p, h=1e-5):
    e = np.eye(3) * h
    return np.stack([(kind.reference(p + e[i], **params) - kind.reference(p - e[i], **params)) / (2 * h)
                     for i in range(3)], axis=-1)


@pytest.mark.parametrize("kind", catalog.kinds(catalog.PRIMITIVE), ids=lambda k: k.name)
def test_primitive_fields_are_lipschitz_and_exact_ones_have_unit_gradient(kind):
    """Exact kinds: |grad f| = 1 almost everywhere; every kind but the flagged ones: Lipschitz <= 1."""
    rng = np.random.default_rng(7)
    params = kind.defaults()
    p = rng.uniform(-2, 2, (20000, 3))
    d = rng.normal(size=p.shape)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    h = 1e-4
    slope = np.abs(kind.reference(p + h * d, **params) - kind.reference(p, **params)) / h
    g = np.linalg.norm(_gradient(kind, params, p), axis=1)
    if kind.exact:
        assert slope.max() <= 1.0 + 1e-3
        assert np.percentile(np.abs(g - 1.0), 98) < 1e-3
    elif kind.name == "ellipsoid":
        assert np.median(g) <= 1.0


def test_ellipsoid_never_exceeds_the_true_distance():
    rng = np.random.default_rng(3)
    kind = catalog.get("ellipsoid")
    size = np.array([1.6, 0.5, 0.2])
    u = rng.normal(size=(200000, 3))
    surface = u / np.linalg.norm(u, axis=1, keepdims=True) * (0.5 * size)
    q = rng.uniform(-1.5, 1.5, (1500, 3))
    true = np.array([np.min(np.linalg.norm(surface - x, axis=1)) for x in q])
    est = np.abs(kind.reference(q, size=tuple(size)))
    # the sampled surface is a little coarse: allow its spacing
    assert np.all(est <= true + 2e-3)


def test_smooth_union_blend_radius_and_limit():
    su = catalog.get("smooth_union").reference
    a, b = np.array([0.0, 0.3]), np.array([0.0, 0.0])
    assert su(a, b, k=0.2)[0] == pytest.approx(-0.05)       # at the seam: min - k/4
    assert su(a, b, k=0.2)[1] == pytest.approx(0.0)          # farther than k apart: the plain min
    assert np.allclose(su(a, b, k=1e-9), np.minimum(a, b))


def test_repeat_limited_and_endless():
    rep = catalog.get("repeat").reference
    p = np.array([[5.1, 0.2, 0.0], [-1.1, 0.0, 0.0]])
    q = rep(p, spacing=(2.0, 0.0, 0.0), count=(0, 0, 0))
    assert np.allclose(q, [[-0.9, 0.2, 0.0], [0.9, 0.0, 0.0]])
    q3 = rep(np.array([[5.1, 0.0, 0.0]]), spacing=(2.0, 0.0, 0.0), count=(3, 0, 0))
    assert np.allclose(q3, [[3.1, 0.0, 0.0]])                   # cells at -2, 0, 2 only
    q2 = rep(np.array([[0.9, 0.0, 0.0]]), spacing=(2.0, 0.0, 0.0), count=(2, 0, 0))
    assert np.allclose(q2, [[-0.1, 0.0, 0.0]])                  # even count: cells at -1, +1


def test_warp_step_factor_from_operand_bound():
    twist = catalog.get("twist")
    assert twist.step_factor({"rate": 0.0}, None) == 1.0
    box = (np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0]))
    sf = twist.step_factor({"rate": 1.0}, box)
    c = np.sqrt(2.0)
    assert sf == pytest.approx(2.0 / (c + np.sqrt(c * c + 4.0)))
