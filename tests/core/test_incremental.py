"""Frame-to-frame reuse (core/incremental.py): a value edit re-packs only what it touched and gives
the data a fresh flatten and pack would; a structure change generates again."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from addon.core import codegen, preset, reference
from addon.core.incremental import SceneCache
from addon.core.preset import PAPER_SCENES
from addon.core.scene import Light, Material, Transform, make_node
from addon.studies.latency import grid_scene


def _replace_node(nodes, name, fn):
    """The tree with node `name` replaced by fn(node); every other node stays the same object."""
    out, hit = [], False
    for n in nodes:
        if n.name == name:
            out.append(fn(n))
            hit = True
            continue
        kids, h = _replace_node(n.children, name, fn)
        if h:
            out.append(dataclasses.replace(n, children=kids))
            hit = True
        else:
            out.append(n)
    return tuple(out), hit


def edit(scene, name, fn):
    objects, hit = _replace_node(scene.objects, name, fn)
    assert hit, name
    return dataclasses.replace(scene, objects=objects)


def moved(dx=0.25, dz=-0.1):
    def f(n):
        t = n.transform
        return dataclasses.replace(n, transform=dataclasses.replace(
            t, location=(t.location[0] + dx, t.location[1], t.location[2] + dz)))
    return f


def first_primitive(scene):
    """The first primitive without a checker."""
    return next(n for n in scene.walk() if n.spec.category == "primitive" and not n.material.has_checker)


@pytest.mark.parametrize("name", PAPER_SCENES)
def test_a_value_edit_repacks_what_it_touched_and_matches_a_fresh_pack(name):
    scene = preset.load(name)
    cache = SceneCache()
    first = cache.prepare(scene)
    assert first.rebuilt and first.repacked == len(first.gen.flat.nodes)
    target = first_primitive(scene)
    for step, change in enumerate([moved(), moved(-0.5, 0.2),
                                   lambda n: n.with_params(**{p.name: p.as_floats(n.param(p.name))[0] * 1.1
                                                              for p in n.spec.params[:1] if p.type == "float"}),
                                   lambda n: dataclasses.replace(n, material=dataclasses.replace(n.material, color=(0.1, 0.9, 0.2)))]):
        scene = edit(scene, target.name, change)
        got = cache.prepare(scene)
        assert not got.rebuilt, f"edit {step} generated the code again"
        assert got.gen.topology == first.gen.topology
        assert 1 <= got.repacked <= _depth(scene.objects, target.name)
        fresh = codegen.generate(scene)
        if not fresh.flat.groups:
            np.testing.assert_array_equal(got.data, fresh.pack(scene))
        pts = np.random.default_rng(step).uniform(-6, 6, size=(2000, 3))
        np.testing.assert_allclose(reference.evaluate(got.gen.flat, pts), reference.evaluate(fresh.flat, pts),
                                   rtol=0, atol=1e-6)


def _depth(nodes, name, d=1):
    """The node's depth in the tree (1 for a root): the nodes an edit of it re-packs at most."""
    for n in nodes:
        if n.name == name:
            return d
        found = _depth(n.children, name, d + 1)
        if found:
            return found
    return 0


def test_1200_primitives_moving_one_touches_one_and_its_cluster():
    scene = grid_scene()
    cache = SceneCache()
    first = cache.prepare(scene)
    assert first.rebuilt and first.gen.flat.groups
    for i, name in enumerate(["P5", "P600", "P1199"]):    # rows of spheres, boxes and tori
        scene = edit(scene, name, moved(3.0 * (i + 1), 0.5))     # far: out of its cluster's old bound
        got = cache.prepare(scene)
        assert not got.rebuilt and got.repacked == 2           # the node and the union
        fresh = codegen.generate(scene)
        pts = np.concatenate([np.random.default_rng(i).uniform(-2, 22, size=(3000, 3)),
                              [fn.world[:3, 3] for fn in fresh.flat.nodes if fn.node.name == name]])
        np.testing.assert_allclose(reference.evaluate(got.gen.flat, pts), reference.evaluate(fresh.flat, pts),
                                   rtol=0, atol=1e-6)
        # the packed cluster bounds hold the moved member
        grouped = [g for g in got.gen.flat.groups.values() if any(m.node.name == name for m in g.members)]
        assert grouped


def test_lights_camera_and_settings_change_no_code():
    scene = preset.load("sponza")
    cache = SceneCache()
    cache.prepare(scene)
    li = scene.lights[0]
    scene = dataclasses.replace(scene, lights=(dataclasses.replace(li, energy=li.energy * 2), *scene.lights[1:]),
                                camera=dataclasses.replace(scene.camera, lens=scene.camera.lens * 1.2))
    got = cache.prepare(scene)
    assert not got.rebuilt and got.repacked == 0
    np.testing.assert_array_equal(got.data, codegen.generate(scene).pack(scene))
    assert not cache.prepare(scene.with_render(spp=4)).rebuilt


@pytest.mark.parametrize("change", ["rotate", "add", "kind", "checker", "light", "shadows", "degenerate"])
def test_a_structure_change_generates_again(change):
    scene = preset.load("primitives")
    cache = SceneCache()
    cache.prepare(scene)
    target = first_primitive(scene)
    if change == "rotate":
        scene = edit(scene, target.name, lambda n: dataclasses.replace(
            n, transform=Transform(n.transform.location, (0.0, 0.0, 0.4), n.transform.scale)))
    elif change == "add":
        scene = dataclasses.replace(scene, objects=scene.objects + (make_node("New", "sphere", {}),))
    elif change == "kind":
        scene = edit(scene, target.name, lambda n: make_node(n.name, "box", {}))
    elif change == "checker":
        scene = edit(scene, target.name, lambda n: dataclasses.replace(n, material=Material(checker_size=0.5)))
    elif change == "light":
        scene = dataclasses.replace(scene, lights=scene.lights + (Light(type="POINT", name="Extra"),))
    elif change == "shadows":
        scene = scene.with_render(shadows=not scene.render.shadows)
    else:
        scene = edit(scene, target.name, lambda n: dataclasses.replace(
            n, transform=dataclasses.replace(n.transform, scale=(1.0, 0.0, 1.0))))
    got = cache.prepare(scene)
    assert got.rebuilt
    np.testing.assert_array_equal(got.data, codegen.generate(scene).pack(scene))
