"""`python -m addon stress`: the contract's report.json, the summary, and a failing case failing."""
import dataclasses
import json

from addon.studies import stress
from tests.helpers import run_main


def test_stress_writes_the_contract_report(tmp_path):
    names = ["inside_solid", "smooth_extremes", "far_content"]
    code, out, err = run_main("stress", "--cases", *names, "--out", tmp_path / "s")
    assert code == 0, out + err
    report = json.loads((tmp_path / "s" / "report.json").read_text())
    assert report["passed"] is True
    assert [c["name"] for c in report["cases"]] == [c.name for c in stress.CASES if c.name in names]
    for c in report["cases"]:
        assert c["passed"] is True and c["nan_pixels"] == 0
        assert set(c["methods"]) == set(stress.STRESS_METHODS)
        for m in c["methods"].values():
            assert {"nan_pixels", "step_limit_fraction", "max_evaluations", "missed_pixels", "depth_max_rel",
                    "depth_median_rel"} <= set(m)
            assert 0.0 <= m["depth_median_rel"] < 1e-2
            assert m["max_evaluations"] > 0
    md = (tmp_path / "s" / "report.md").read_text()
    assert "3 of 3 cases passed" in md and "| far_content |" in md


def test_a_case_over_its_limits_fails_and_the_command_says_so(renderer):
    # the grazing plane with no allowance for rays at the step limit: plain sphere tracing with the
    # old limit of 1024 steps runs out there (the rows just below the horizon need ~1500)
    case = next(c for c in stress.CASES if c.name == "grazing_plane")
    strict = dataclasses.replace(case, max_step_limit_fraction=0.0)
    r = stress.run_case(renderer, strict, methods=("sphere:max_steps=1024",))
    assert r["passed"] is False and r["methods"]["sphere:max_steps=1024"]["step_limit_fraction"] > 0
    assert r["nan_pixels"] == 0


def test_at_least_twelve_cases_cover_the_issue():
    names = {c.name for c in stress.CASES}
    assert len(names) >= 12
    assert {"far_content", "tiny_features", "grazing_plane", "inside_solid", "inside_hollow", "nonuniform_scale",
            "deep_tree", "many_primitives", "repetition_crossing", "smooth_extremes", "overshoot", "zero_size",
            "parameter_extremes"} <= names


def test_the_readme_gets_one_line_and_the_docs_page_the_table(tmp_path):
    readme, page = tmp_path / "README.md", tmp_path / "docs" / "benchmark.md"
    page.parent.mkdir()
    readme.write_text("# x\n<!-- stress-summary:begin -->\nold\n<!-- stress-summary:end -->\n")
    page.write_text("# y\n<!-- stress:begin -->\nold\n<!-- stress:end -->\n")
    out = tmp_path / "docs" / "stress"
    code, _, err = run_main("stress", "--cases", "inside_solid", "--out", out, "--readme", readme, page)
    assert code == 0, err
    line = readme.read_text().split("<!-- stress-summary:begin -->\n")[1].split("\n<!-- stress-summary:end -->")[0]
    assert line.startswith("1 of 1 cases passed at ") and "[docs/stress/report.md](docs/stress/report.md)" in line
    assert "\n" not in line and "| inside_solid |" not in line
    table = page.read_text()
    assert "old" not in table and "| inside_solid | the camera inside a solid sphere | yes |" in table
    assert f"Made by `python -m addon stress --out {out} --readme {readme} {page}`" in table


def test_the_warp_rate_measurement_runs():
    from addon.studies import warp_rates
    rows = warp_rates.measure(size=(32, 18), rates=(6,), kinds=("twist",))
    assert len(rows) == 1 and set(warp_rates.METHODS) <= set(rows[0])
    assert rows[0]["relaxed"] <= 0.05 and "| twist | 6 |" in warp_rates.table(rows)


def test_rays_below_a_grazing_horizon_finish_within_the_iteration_budget():
    """Issue 24, item 7: the sunk pebbles seen level. With their tile's lists alone (as before) the
    rays just below the horizon walk ~160 pebbles at every step and reach the iteration budget, and
    sphere tracing stops short; leaving them for the cells' lists after RAY_CELLS_AFTER iterations,
    no pixel is capped and skipping adds no error over sphere against the converged image."""
    from addon.studies import grazing_horizon
    before, now = grazing_horizon.measure(size=(128, 72), spps=(1,), shadows=(False,))
    assert before["lists"] == "tile lists only" and before["sphere_capped"] > 0
    assert now["sphere_capped"] == 0 and now["skipping_capped"] == 0
    assert now["missed_fraction"] <= 0.001
    assert now["added_db"] <= 0.2
    assert "| cells after the budget |" in grazing_horizon.report([before, now])


def test_the_stress_suite_holds_the_grazing_pebbles(renderer):
    r = stress.run_case(renderer, next(c for c in stress.CASES if c.name == "sunk_spheres"),
                        methods=("sphere", "skipping"))
    assert r["passed"] is True and r["reference_capped_pixels"] == 0


def test_the_scale_limit_is_where_the_methods_still_agree():
    """Issue 24, item 8: a ball squashed 1e8:1 was a dark quad with culling and an infinite plane
    without; at the limit (flatten.MAX_SCALE_RATIO, 100:1) every method draws the analytic disc, past
    it they disagree (studies/scale_ratio.py renders past the limit to show it)."""
    from addon.core import flatten
    from addon.studies import scale_ratio
    m = ("sphere", "skipping:cull=true")
    at, past = scale_ratio.measure(size=(160, 90), ratios=(flatten.MAX_SCALE_RATIO, 1e8), methods=m, kinds=("sphere",))
    assert max(at[x] for x in m) < 0.01 and abs(at[m[0]] - at[m[1]]) < 0.002
    assert abs(past[m[0]] - past[m[1]]) > 0.05
    assert flatten.MAX_SCALE_RATIO == 100.0 and "| sphere | 1e+02 |" in scale_ratio.table([at], m)


def test_the_warp_limit_is_where_the_methods_still_agree():
    """At the largest rate the kinds allow on the measured box every method misses at most 0.2 % of
    sphere tracing's surface; at 100 rad/m (refused now) they missed up to 40 %."""
    from addon.studies import warp_rates
    rows = warp_rates.measure(size=(128, 72), rates=(15, 100))
    for r in rows:
        worst = max(r[m] for m in warp_rates.METHODS)
        assert (worst <= 0.002) if r["rate"] == 15 else (worst > 0.05 and r["refused"])
