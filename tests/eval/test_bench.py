"""`python -m addon bench` end to end on a tiny frame: the rows of results.json, results.md, the plots,
the README sections it rewrites, `--tables-from`, and its bad inputs."""
import json
import shutil

import pytest

from tests.helpers import run_main

README = """# x

<!-- bench-front:begin -->
<!-- bench-front:end -->

<!-- bench-spp1-noshadows:begin -->
old
<!-- bench-spp1-noshadows:end -->

<!-- bench-table1:begin -->
<!-- bench-table1:end -->

<!-- bench-bounds:begin -->
<!-- bench-bounds:end -->

<!-- bench-figures:begin -->
<!-- bench-figures:end -->
"""
ROW_KEYS = {"scene", "label", "method", "width", "height", "spp", "shadows", "frame_ms", "frame_ms_runs",
            "compile_ms", "device", "steps", "steps_per_pixel", "prepass_per_pixel", "primary_per_pixel",
            "shadow_per_pixel", "psnr", "ssim", "flip", "missed_pixels", "missed_fraction",
            "primitive_per_pixel", "untraced_fraction", "settings", "ms_per_million_evaluations"}


@pytest.fixture(scope="module")
def bench_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("bench")
    readme = d / "README.md"
    readme.write_text(README)
    out = d / "b"
    code, stdout, err = run_main("bench", "--scenes", "primitives", "--methods", "sphere", "skipping",
                                 "skipping:bounds=true", "--spp", "1", "--shadows", "off", "--size", "64x36",
                                 "--repeats", "2", "--warmup", "0", "--out", out, "--readme", readme)
    assert code == 0, err
    # the progress bar: one line per frame (not a terminal here), counting up to the total
    progress = [line for line in err.splitlines() if line.startswith("[")]
    assert [line.split("] ")[1].split()[0] for line in progress] == ["1/4", "2/4", "3/4", "4/4"]
    assert "ETA" in progress[-1] and "#" * 28 in progress[-1]
    return out, readme


def test_results_json_has_a_row_per_run_with_the_contract_fields(bench_run):
    out, _ = bench_run
    data = json.loads((out / "results.json").read_text())
    rows = data["rows"]
    assert [r["label"] for r in rows] == ["sphere", "skipping", "skipping:bounds=true", "fixed cost"]
    for r in rows:
        assert ROW_KEYS <= set(r), ROW_KEYS - set(r)
        assert len(r["frame_ms_runs"]) == 2 and r["frame_ms"] > 0
        assert set(r["steps"]) >= {"prepass", "primary", "shadow", "total"}
        assert r["primitive_per_pixel"] > 0
        assert r["ms_per_million_evaluations"] == pytest.approx(r["frame_ms"] / (r["steps"]["total"] / 1e6))
    sphere, skipping, bounded, fixed = rows
    # the fixed cost: every ray starts at the ground truth's hit and takes one step, shaded as usual
    assert fixed["group"] == "fixed" and fixed["primary_per_pixel"] <= 1.0 and fixed["missed_pixels"] == 0
    assert sphere["psnr_infinite"] and sphere["flip"] == 0.0
    assert skipping["prepass_per_pixel"] > 0 and skipping["steps_per_pixel"] < sphere["steps_per_pixel"]
    assert bounded["primitive_per_pixel"] < skipping["primitive_per_pixel"]
    assert data["meta"]["command"].startswith("python -m addon bench")


def test_tables_plots_and_readme_sections(bench_run):
    out, readme = bench_run
    for name in ("results.md", "time_vs_error.png", "steps_primitives.png", "flip_primitives.png"):
        assert (out / name).stat().st_size > 0, name
    md = (out / "results.md").read_text()
    assert "## Table 1" in md and "## Bounding volumes" in md
    text = readme.read_text()
    assert "old" not in text and "Made by `python -m addon bench" in text
    assert "| Primitives | skipping |" in text
    assert "](b/time_vs_error.png)" in text
    # the headline: skipping against sphere (relaxed and ipr did not run), linking the full tables
    front = text.split("<!-- bench-front:begin -->")[1].split("<!-- bench-front:end -->")[0]
    (row,) = [line for line in front.splitlines() if line.startswith("| Primitives |")]
    rows = {r["label"]: r for r in json.loads((out / "results.json").read_text())["rows"]}
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[:5] == ["Primitives", "off", f"{rows['sphere']['frame_ms'] / rows['skipping']['frame_ms']:.2f}x",
                         "-", "-"]
    assert cells[5] == f"{rows['sphere']['steps_per_pixel']:.1f} -> {rows['skipping']['steps_per_pixel']:.1f}"
    assert "every table: [b/results.md](b/results.md)" in front


def _rows(device, frame_ms=(40.0, 20.0)):
    base = {"scene": "primitives", "spp": 1, "shadows": False, "width": 64, "height": 36, "device": device,
            "steps_per_pixel": 10.0, "ms_per_million_evaluations": 1.0, "settings": {}, "missed_pixels": 0,
            "missed_fraction": 0.0, "psnr": 50.0, "psnr_infinite": False}
    return [dict(base, label="sphere", frame_ms=frame_ms[0]), dict(base, label="skipping", frame_ms=frame_ms[1])]


@pytest.mark.parametrize("device, absolute", [("llvmpipe (LLVM 15.0.6, 256 bits)", False),
                                              ("NVIDIA H100 PCIe/PCIe/SSE2", True)])
def test_a_cpu_renderers_times_are_ratios_and_a_gpus_are_milliseconds(device, absolute):
    from addon.studies import tables
    assert tables.gpu_times(_rows(device)) is absolute
    headline = tables.headline(_rows(device), 1, ["sphere", "skipping"])
    row = headline.splitlines()[2]
    assert row.startswith("| Primitives | off | " + ("40 ms" if absolute else "1.00x") + " (10.0) | 2.00x (10.0) |")
    table1 = tables.table1(_rows(device), ["sphere", "skipping"])
    assert ("(frame ms;" in table1) is absolute and ("| Primitives | 40 (10.0) | 20 (10.0) |" in table1) is absolute


def test_tables_from_rebuilds_the_same_tables_without_rendering(bench_run, tmp_path):
    """Regenerating in place (the way docs/bench is refreshed) gives the same files, byte for byte."""
    out, readme = bench_run
    copy = tmp_path / "b"
    shutil.copytree(out, copy)
    (copy / "results.md").write_text("stale")
    new_readme = tmp_path / "README.md"
    new_readme.write_text(README)
    code, stdout, err = run_main("bench", "--tables-from", copy / "results.json", "--out", copy,
                                 "--readme", new_readme)
    assert code == 0, err
    assert new_readme.read_text() == readme.read_text()
    assert (copy / "results.md").read_text() == (out / "results.md").read_text()


@pytest.mark.parametrize("content", [None, "{not json", json.dumps({"rows": []})])
def test_tables_from_a_bad_file_is_one_line_and_exit_2(tmp_path, content):
    path = tmp_path / "results.json"
    if content is not None:
        path.write_text(content)
    code, _, err = run_main("bench", "--tables-from", path, "--out", tmp_path / "b")
    assert code == 2
    assert err.count("\n") == 1 and "--tables-from" in err


def test_tables_from_several_runs_merges_their_rows_and_names_both_commands(bench_run, tmp_path):
    out, _ = bench_run
    data = json.loads((out / "results.json").read_text())
    for r in data["rows"]:
        r["spp"] = 4                            # a second run, as if at 4 samples per pixel
    data["meta"]["command"] = "python -m addon bench --spp 4"
    second = tmp_path / "second.json"
    second.write_text(json.dumps(data))
    readme = tmp_path / "README.md"
    readme.write_text(README.replace("bench-spp1-noshadows", "bench-spp4-noshadows"))
    page = tmp_path / "docs" / "benchmark.md"              # a docs page holding a long table
    page.parent.mkdir()
    page.write_text("# y\n\n<!-- bench-table1:begin -->\n<!-- bench-table1:end -->\n")
    code, _, err = run_main("bench", "--tables-from", out / "results.json", second, "--out", tmp_path / "b",
                            "--readme", readme, page)
    assert code == 0, err
    text = readme.read_text()
    assert "| Primitives | skipping |" in text.split("bench-spp4-noshadows:end")[0]
    assert "--spp 4`" in text and "` and `python -m addon bench --spp 4`" in text
    assert "**SSAA x4, no shadows**" in page.read_text() and "[../b/results.md]" not in page.read_text()
    assert "every table: [b/results.md](b/results.md)" in text


def test_a_page_without_bench_sections_is_one_line_and_exit_2(bench_run, tmp_path):
    out, _ = bench_run
    page = tmp_path / "notes.md"
    page.write_text("# nothing generated here\n")
    code, _, err = run_main("bench", "--tables-from", out / "results.json", "--out", tmp_path / "b",
                            "--readme", page)
    assert code == 2 and err.count("\n") == 1 and "notes.md" in err and "bench-front" in err
    assert page.read_text() == "# nothing generated here\n"
    code, _, err = run_main("bench", "--tables-from", out / "results.json", "--out", tmp_path / "c",
                            "--readme", tmp_path / "missing.md")
    assert code == 2 and "missing.md" in err and not (tmp_path / "c").exists()     # said before anything


def test_an_interrupted_run_keeps_its_rows_and_resumes_where_it_stopped(tmp_path):
    """Rows are written as they come; --resume renders only what results.json lacks; a preset path
    names its rows and plots after the file."""
    out = tmp_path / "b"
    scene = tmp_path / "my scene.json"
    shutil.copy("presets/primitives.json", scene)
    args = ["bench", "--scenes", str(scene), "--spp", "1", "--shadows", "off", "--size", "32x18",
            "--repeats", "1", "--warmup", "0", "--out", out]
    code, _, err = run_main(*args, "--methods", "sphere", "relaxed")
    assert code == 0, err
    first = json.loads((out / "results.json").read_text())["rows"]
    assert [r["label"] for r in first] == ["sphere", "relaxed", "fixed cost"]
    assert {r["scene"] for r in first} == {"my scene"} and (out / "steps_my scene.png").exists()
    code, _, err = run_main(*args, "--methods", "sphere", "relaxed", "skipping", "--resume")
    assert code == 0, err
    progress = [line for line in err.splitlines() if line.startswith("[")]
    assert len(progress) == 1 and "skipping" in progress[0]          # only the new configuration ran
    data = json.loads((out / "results.json").read_text())
    assert [r["label"] for r in data["rows"]] == ["sphere", "relaxed", "fixed cost", "skipping"]
    assert data["rows"][:3] == first and data["meta"]["resumed"]


def test_a_bad_scene_is_one_line_before_anything_renders(tmp_path):
    code, _, err = run_main("bench", "--scenes", "primitives", "no/such/scene.json", "--out", tmp_path / "b")
    assert code == 2 and err.count("\n") == 1 and "scene.json" in err
    assert not (tmp_path / "b" / "results.json").exists()


def test_frames_are_timed_in_rounds_and_report_their_fastest(bench_run, tmp_path):
    """Every row keeps its rounds and reports the fastest; a file timed in rounds whose rows still
    hold the median (an earlier version) is read back with its fastest round too."""
    from addon.studies.bench import load_json, timing_note
    out, _ = bench_run
    data = json.loads((out / "results.json").read_text())
    assert data["meta"]["rounds"] is True and data["meta"]["statistic"] == "fastest"
    for r in data["rows"]:
        assert r["frame_ms"] == min(r["frame_ms_runs"])
    old = json.loads(json.dumps(data))
    del old["meta"]["statistic"]
    for r in old["rows"]:
        r["frame_ms_runs"] = [r["frame_ms"] * 1.5, r["frame_ms"], r["frame_ms"] * 2.0]
        r["frame_ms"] *= 1.5                                       # the median of those three
        if r.get("ms_per_million_evaluations"):
            r["ms_per_million_evaluations"] *= 1.5
    path = tmp_path / "results.json"
    path.write_text(json.dumps(old))
    rows, meta = load_json(path)
    for a, b in zip(rows, data["rows"]):
        assert a["frame_ms"] == pytest.approx(b["frame_ms"])
        if b.get("ms_per_million_evaluations"):
            assert a["ms_per_million_evaluations"] == pytest.approx(b["ms_per_million_evaluations"])
    assert "fastest of" in timing_note(meta)


def _small_bench(out, *extra, size="32x18", methods=("sphere",)):
    return run_main("bench", "--scenes", "primitives", "--spp", "1", "--shadows", "off", "--size", size,
                    "--repeats", "1", "--warmup", "0", "--out", out, "--methods", *methods, *extra)


def test_running_again_refuses_to_lose_the_rows_without_resume_or_overwrite(tmp_path):
    """Issue 24, item 2: the same command again overwrote the earlier rows at its first new row."""
    out = tmp_path / "b"
    assert _small_bench(out, methods=("sphere", "relaxed"))[0] == 0
    before = (out / "results.json").read_bytes()
    code, _, err = _small_bench(out, methods=("sphere", "relaxed"))
    assert code == 2 and err.count("\n") == 1, err
    assert "holds 3 rows of an earlier run" in err and "--resume" in err and "--overwrite" in err
    assert (out / "results.json").read_bytes() == before
    code, _, err = _small_bench(out, "--resume", "--overwrite")
    assert code == 2 and "choose one" in err
    assert _small_bench(out, "--overwrite")[0] == 0
    assert [r["label"] for r in json.loads((out / "results.json").read_text())["rows"]] == ["sphere", "fixed cost"]


def test_resume_at_another_size_keeps_the_rows_of_the_first(tmp_path):
    out = tmp_path / "b"
    assert _small_bench(out, methods=("sphere", "relaxed"))[0] == 0
    first = json.loads((out / "results.json").read_text())["rows"]
    code, _, err = _small_bench(out, "--resume", size="40x24")
    assert code == 0, err
    rows = json.loads((out / "results.json").read_text())["rows"]
    assert rows[:len(first)] == first, "the 32x18 rows are kept as they were"
    assert [(r["width"], r["label"]) for r in rows[len(first):]] == [(40, "sphere"), (40, "fixed cost")]


def test_a_resumed_runs_figures_hold_the_earlier_runs_methods(tmp_path):
    """The step-count figure of a resumed run is drawn from every row's images, the earlier
    process's included (they are kept in OUT/figure-data)."""
    out = tmp_path / "b"
    assert _small_bench(out, methods=("sphere", "relaxed"))[0] == 0
    from addon.studies import bench
    seen = []
    real = bench.FigureCollector.write

    def spy(self, out_dir, rows=None):
        written = real(self, out_dir, rows)
        seen.append({s: list(images) for s, images in self.steps.items()})
        return written
    bench.FigureCollector.write = spy
    try:
        code, _, err = _small_bench(out, "--resume", methods=("sphere", "relaxed", "skipping"))
    finally:
        bench.FigureCollector.write = real
    assert code == 0, err
    assert seen == [{"primitives": ["sphere", "relaxed", "skipping"]}]
    assert len(list((out / "figure-data").glob("*.npz"))) == 3


def test_the_scaling_benchmark_refuses_to_lose_its_rows(tmp_path):
    out = tmp_path / "s"
    out.mkdir()
    (out / "results.json").write_text(json.dumps({"command": "x", "size": [48, 27], "rows": [{"layout": "grid"}]}))
    code, _, err = run_main("bench", "--scaling", "--layouts", "grid", "--counts", "4", "--size", "48x27",
                            "--out", out)
    assert code == 2 and err.count("\n") == 1 and "holds 1 row of an earlier run" in err, err
