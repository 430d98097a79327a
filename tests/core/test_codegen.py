"""GLSL generation: only the kinds a scene uses, values out of the source, loops for many siblings."""
import re

import numpy as np

from addon.core import codegen
from addon.core.scene import Light, Material, RenderSettings, Scene, make_node


def _scene(radius=0.5, loc=(0, 0, 0), extra=()):
    return Scene(objects=(make_node("U", "union", children=[
        make_node("S", "sphere", {"radius": radius}, location=loc),
        make_node("B", "box", {"size": (1, 2, 3)}), *extra]),))


def test_map_holds_exactly_the_kinds_used():
    gen = codegen.generate(_scene())
    src = gen.functions["map"]
    called = set(re.findall(r"\b(sd\w+|op\w+)\(", src))
    assert called == {"sdSphere", "sdBox"}                       # a union is a running min()
    bounded = codegen.generate(_scene(), bounds=True).functions["map"]
    assert set(re.findall(r"\b(sd\w+|op\w+)\(", bounded)) == {"sdSphere", "sdBox"}   # and bound tests
    assert gen.kinds_used == ("box", "sphere", "union")


def test_values_live_in_data_not_in_source():
    a = codegen.generate(_scene(radius=0.5, loc=(0, 0, 0)))
    b = codegen.generate(_scene(radius=1.7, loc=(3, -2, 1)))
    assert a.topology == b.topology
    assert a.source() == b.source()
    sa, sb = _scene(0.5), _scene(1.7, (3, -2, 1))
    assert not np.array_equal(a.pack(sa), b.pack(sb))
    assert "1.7" not in b.source()


def test_structure_changes_the_topology():
    base = codegen.generate(_scene()).topology
    assert codegen.generate(_scene(extra=[make_node("T", "torus")])).topology != base
    with_light = Scene(objects=_scene().objects, lights=(Light(type="POINT"),))
    assert codegen.generate(with_light).topology != base
    checker = Scene(objects=(make_node("S", "sphere", material=Material(checker_size=1.0)),))
    plain = Scene(objects=(make_node("S", "sphere"),))
    assert codegen.generate(checker).topology != codegen.generate(plain).topology


def test_many_siblings_compile_as_one_loop():
    spheres = [make_node(f"s{i}", "sphere", {"radius": 0.1}, location=(i, 0, 0)) for i in range(1000)]
    gen = codegen.generate(Scene(objects=tuple(spheres)))
    src = gen.functions["map"]
    assert src.count("sdSphere(") == 1
    assert "c < 32" in src and "in clusters of 32" in src       # sqrt(1000) clusters of 32, bound-tested
    assert len(src) < 1500
    # the loop's stride walks blocks laid out contiguously (in a spatial order), then the clusters' bounds
    (group,) = gen.flat.groups.values()
    bases = [m.base for m in group.members]
    assert np.all(np.diff(bases) == group.stride)
    assert group.cluster_base == bases[-1] + group.stride
    # large groups run over bounded clusters with or without subtree bounds (llvmpipe caps a shader
    # invocation at 65535 loop iterations; a plain loop over 1000 would reach it in 66 steps)


def test_empty_operators_contribute_nothing():
    gen = codegen.generate(Scene(objects=(make_node("U", "union"), make_node("S", "sphere"))))
    assert "opUnion" not in gen.functions["map"]
    assert "return SDF_FAR" in codegen.generate(Scene()).functions["map"]


def test_feature_defines_follow_the_scene():
    d = codegen.generate(Scene(lights=(Light(type="SPOT"),), render=RenderSettings(shadows=False))).defines
    assert (d["HAS_SPOT"], d["HAS_SUN"], d["SHADOWS"], d["NUM_LIGHTS"]) == (1, 0, 0, 1)
