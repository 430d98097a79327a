"""studies/grid_costs.py, the measurement behind docs/grid_costs.md, runs and reports."""


def test_the_grid_cost_measurement_runs():
    from addon.studies import grid_costs
    rows = grid_costs.measure(resolutions=(16, 24))
    assert {r["mesh"] for r in rows} == {"rock", "sphere"} and all(r["MiB"] > 0 and r["build_ms"] > 0 for r in rows)
    by = {(r["mesh"], r["resolution"]): r for r in rows}
    assert by[("rock", 24)]["MiB"] > by[("rock", 16)]["MiB"]
    frames = grid_costs.frame_costs(size=(48, 27), resolutions=(24,))
    assert frames[0]["missed"] < 0.05
    text = grid_costs.report(rows, frames, [{"mesh": "rock", "resolution": 16, "ms": 12.0, "blender": "5.0.1"}])
    assert "| rock | 5120 | 16 |" in text and {r["builder"] for r in rows} >= {"numpy"}
    assert "| 12 ms |" in text.splitlines()[2]      # Blender's node's column, where bpy measured it


def test_bench_grids_refuses_a_page_it_cannot_write_in_one_line(tmp_path):
    from tests.helpers import run_main
    code, _, err = run_main("bench", "--grids", "--out", tmp_path / "grids.txt")
    assert code == 2 and "give a .md file" in err and err.count("\n") == 1
    code, _, err = run_main("bench", "--grids", "--out", tmp_path / "nowhere" / "grids.md")
    assert code == 2 and "does not exist" in err and err.count("\n") == 1
