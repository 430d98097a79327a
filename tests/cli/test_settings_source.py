"""Each tracer setting is described once (a core/fields.py Field in gpu/settings.py): the command line, the benchmark's
overrides and validation all take its range, choices and help from there."""
import re

import pytest

from addon.core.errors import RenderError, SDFError
from addon.studies.bench import parse_config
from addon.gpu.settings import TraceSettings
from tests.helpers import run_main

RANGED = [n for n in TraceSettings.field_names() if TraceSettings.spec(n).min is not None]


@pytest.mark.parametrize("name", RANGED)
def test_validation_takes_each_range_from_the_description(name):
    spec, kind = TraceSettings.spec(name), TraceSettings.type_of(name)
    ok = TraceSettings().with_(**{name: kind(spec.max)})
    assert getattr(ok, name) == kind(spec.max)
    step = 1 if kind is int else max(abs(spec.max) * 1e-3, 1e-9)
    shown = str(spec.max) if isinstance(spec.max, int) else f"{spec.max:g}"
    with pytest.raises(RenderError, match=f"setting {name} is .*, above its maximum {re.escape(shown)}"):
        TraceSettings().with_(**{name: kind(spec.max + step)})
    with pytest.raises(RenderError, match="below its minimum"):
        parse_config(f"skipping:{name}={kind(spec.min - step)}")


def test_the_command_line_offers_what_the_descriptions_say_with_their_help_and_range():
    code, out, _ = run_main("render", "--help")
    assert code == 0
    text = " ".join(out.split())
    for name in TraceSettings.field_names()[1:]:         # (--method has the command line's own default)
        spec = TraceSettings.spec(name)
        flag = "--" + ("no-" if TraceSettings.type_of(name) is bool and getattr(TraceSettings(), name) else "") \
            + name.replace("_", "-")
        assert (flag + " " in text) == bool(spec.cli), name
        if spec.cli:
            assert " ".join(spec.description.split())[:40] in text, name
    assert "(default 4, 2 to 8)" in text                  # lowres_factor's range, from its description


def test_a_setting_out_of_its_range_on_the_command_line_is_one_line_and_exit_code_2(tmp_path):
    code, _, err = run_main("render", "--preset", "primitives", "--no-blender", "--size", "32x18",
                            "--lowres-factor", "9", "--out", str(tmp_path / "x.png"))
    err = err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "setting lowres_factor is 9, above its maximum 8" in err[0]
    assert not (tmp_path / "x.png").exists()


def test_benchmark_overrides_are_parsed_by_the_settings_types():
    cfg = parse_config("skipping:cull=on,lowres_factor=8,head_start=paper,scale_factor=1.01")
    s = cfg.settings
    assert (s.cull, s.lowres_factor, s.head_start, s.scale_factor) == (True, 8, "paper", 1.01)
    with pytest.raises(SDFError, match="cull must be a bool, got 'maybe'"):
        parse_config("skipping:cull=maybe")
    with pytest.raises(RenderError, match="unknown head start mode 'fast' \\(choose from conservative, paper\\)"):
        parse_config("skipping:head_start=fast")
