"""The driver microbenchmarks run end to end (their numbers are for `python -m addon micro`, never
asserted here: speed is measured in benchmarks, not in timed tests)."""
import math

from addon.eval import micro


def test_every_case_runs_and_the_table_lists_it():
    cases = micro.run(size=(64, 36), runs=1)
    groups = {c.group for c in cases}
    assert groups == {"branches", "loops", "reads", "GIL"}
    assert len([c for c in cases if c.group == "GIL"]) == 2
    assert all(math.isfinite(c.ms) and c.ms >= 0.0 for c in cases)
    text = micro.table(cases, "device", (64, 36))
    assert all(f"| {c.group} | {c.label} |" in text for c in cases)
