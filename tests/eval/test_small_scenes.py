"""The small-scenes measurement runs end to end (its times are for the docs page, not asserted)."""
from addon.studies import small_scenes


def test_the_small_scenes_table_lists_every_configuration_of_both_scenes():
    rows = small_scenes.measure(size=(32, 18), rounds=1)
    assert len(rows) == 2 * 2 * len(small_scenes.configs())
    text = small_scenes.table(rows)
    assert text.count("**") == 2 * 2 * 2 and "skipping, shadow pre-pass on" in text
    on = [r for r in rows if r["config"] == "skipping, shadow pre-pass on" and r["shadows"]]
    assert all("prepass" in r["pass_ms"] for r in on)
