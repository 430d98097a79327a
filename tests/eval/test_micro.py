"""The driver microbenchmarks run end to end (their numbers are for `python -m addon micro`, never
asserted here: speed is measured in benchmarks, not in timed tests)."""
import math

from addon.studies import micro


def test_every_case_runs_and_the_table_lists_it():
    cases = micro.run(size=(64, 36), runs=1)
    groups = {c.group for c in cases}
    assert groups == {"branches", "loops", "reads", "GIL", "loop cap", "compile", "variants"}
    cap = [c.ms for c in cases if c.group == "loop cap"]
    assert cap[0] == 60000                                   # every driver runs what fits
    for ran, asked in zip(cap[1:], (70000, 70000)):          # all of it, or up to llvmpipe's cap over all loops
        assert ran == asked or 65000 < ran <= 65536, ran
    assert len([c for c in cases if c.group == "GIL"]) == 2
    assert all(math.isfinite(c.ms) and c.ms >= 0.0 for c in cases)
    text = micro.table(cases, "device", (64, 36))
    assert all(f"| {c.group} | {c.label} |" in text for c in cases)
