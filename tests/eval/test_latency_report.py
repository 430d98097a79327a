"""The latency command's README line, from rows as blender/studies/latency.py measures them (the measuring
itself runs in Blender: `python -m addon latency`)."""
from addon.studies import latency


def _row(scene, first, full, outside, rebuild, generated=False):
    return {"scene": scene, "device": "llvmpipe", "edits": 10, "spp": 4, "first_ms_median": first,
            "full_ms_median": full, "outside_gl_ms_median": outside, "full_rebuild_ms_median": rebuild,
            "code_generated": generated}


def test_the_summary_gives_the_ranges_over_the_scenes_and_links_the_table(tmp_path):
    rows = [_row("Primitives", 364.2, 1335.0, 1.09, 8.3), _row("Grid 1200", 2825.0, 9694.0, 7.6, 348.0)]
    line = latency.summary(rows, tmp_path / "docs" / "latency" / "results.md", tmp_path / "README.md", "cmd")
    assert "the first image 364 to 2825 ms after the edit" in line
    assert "full quality (4 samples) 1335 to 9694 ms" in line and "1.1 to 7.6 ms of CPU" in line
    assert "8 to 348 ms for reading and generating everything" in line
    assert "no edit generated or compiled code" in line and line.endswith("Made by `cmd`.")
    assert "[docs/latency/results.md](docs/latency/results.md)" in line
    page = tmp_path / "docs" / "benchmark.md"
    assert "[latency/results.md]" in latency.summary(rows, tmp_path / "docs" / "latency" / "results.md", page, "c")
    rows[1]["code_generated"] = True
    assert "code was generated on some edits" in latency.summary(rows, tmp_path / "r.md", tmp_path / "R.md", "c")
