"""`python -m addon profile`: the frame with parts of the full pass left out, side by side."""
from tests.helpers import run_main


def test_profile_cuts_the_frame_part_by_part(renderer):
    from addon.core import preset
    from addon.studies import profile
    from addon.gpu.settings import method_defaults
    scene = preset.load("primitives").with_render(shadows=False)
    rows = profile.profile(scene, method_defaults("skipping"), (48, 27), rounds=1, renderer=renderer)
    assert [r.label for r in rows][0] == "frame (skipping)" and len(rows) == 6
    frame, fixed, *_, empty = rows
    assert "prepass" in frame.pass_ms and frame.evaluations_per_pixel > 5
    assert fixed.evaluations_per_pixel <= 1.0                    # every ray starts at its hit: one step
    assert empty.evaluations_per_pixel == 0.0                    # the pass writes constants
    text = profile.table(rows)
    for part in ("the trace beyond its first step", "shading", "normals", "materials", "one more step"):
        assert part in text


def test_profile_command_writes_its_table(tmp_path):
    out = tmp_path / "p.md"
    code, stdout, err = run_main("profile", "--preset", "columns", "--size", "32x18", "--rounds", "1",
                                 "--no-shadows", "--out", out)
    assert code == 0, err
    assert "| part of the frame |" in stdout and out.read_text().startswith("`python -m addon profile")
    code, _, err = run_main("profile", "--preset", "columns", "--rounds", "0")
    assert code == 2 and "--rounds" in err
