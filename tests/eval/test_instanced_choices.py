"""The two choices' measurement runs end to end, and its round boxes are the shapes they stand for."""
import numpy as np

from addon.core.scene import Scene, make_node
from addon.studies import instanced_choices


def test_spheres_boxes_and_capsules_are_the_round_boxes_they_are_written_as(renderer):
    scene = Scene(objects=(make_node("g", "union", children=[
        make_node("s", "sphere", {"radius": 0.4}, location=(-1, 0, 0)),
        make_node("b", "box", {"size": (0.6, 0.3, 0.9)}, location=(0, 0, 0), rotation_euler=(0.3, 0.2, 0.1)),
        make_node("c", "capsule", {"radius": 0.2, "height": 1.1}, location=(1, 0, 0)),
        make_node("short", "capsule", {"radius": 0.3, "height": 0.2}, location=(2, 0, 0))]),))
    rounded = Scene(objects=tuple(instanced_choices.as_round_boxes(o) for o in scene.objects))
    assert {n.kind for n in rounded.walk()} == {"union", "round_box"}
    pts = np.random.default_rng(0).uniform(-3, 3, (4000, 3))
    a, b = renderer.evaluate(scene, pts), renderer.evaluate(rounded, pts)
    np.testing.assert_allclose(b, a, rtol=0, atol=2e-6)


def test_the_choices_table_lists_every_case():
    m = instanced_choices.measure(size=(32, 18), rounds=1, cases=(("grid", 16),), family_cases=(("grid", 16),))
    text = instanced_choices.table(m)
    assert "| grid | 16 |" in text and text.count("| grid | 16 |") == 2
    assert all(m["lists"][0][k] > 0 for k in ("both", "cells", "tiles"))


def test_the_list_cost_measurement_runs():
    from addon.studies import list_costs
    (row,) = list_costs.measure(counts=(100,), size=(48, 27), moves=1)
    assert row["layout"] == "instanced" and row["build_cpu_ms"] > 0 and row["move_cpu_ms"] > 0
    assert "| 100 | instanced |" in list_costs.table([row])
