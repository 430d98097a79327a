"""The shadow-evaluation breakdown: its three parts add up to the whole, and counting changes no pixel."""
import numpy as np

from addon.core import preset
from addon.studies import shadow_budget
from addon.gpu.settings import method_defaults


def test_the_parts_of_skippings_shadow_evaluations_add_up_to_the_whole():
    rows = shadow_budget.measure((96, 54), scenes=("columns",))
    x = rows[0]
    assert x[1] > 0 and x[3] > 0                  # rays trace off their surface; some have nothing to skip
    assert abs(x[1] + x[2] + x[3] - x["skipping"]) < 1e-6 * x["skipping"]
    text = shadow_budget.table(rows)
    assert text.count("\n| columns |") == 1 and "x |" in text


def test_counting_only_part_of_the_shadow_steps_changes_no_pixel(renderer):
    scene = preset.load("columns").with_render(shadows=True)
    s = method_defaults("skipping").with_(shadow_prepass="on")
    a = renderer.render(scene, s, size=(64, 36))
    b = renderer.render(scene, s.with_(shadow_count=3), size=(64, 36))
    assert np.array_equal(a.rgba, b.rgba)
    assert b.stats.steps.shadow < a.stats.steps.shadow
