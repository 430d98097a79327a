"""The checker-filter measurement runs end to end on a tiny frame and writes its table."""
import math

from addon.studies import filtering
from tests.helpers import run_main


def test_the_filter_measurement_writes_a_row_per_scene_and_sample_count(tmp_path):
    out = tmp_path / "f.md"
    code, printed, _ = run_main("filtering", "--size", "32x18", "--out", out)
    assert code == 0
    text = out.read_text()
    # the page quotes the command that made it, as the registry runs it
    assert text.startswith("# The checker's footprint filter\n\n`python -m addon filtering --size 32x18 --out ")
    assert printed in text
    assert all(f"| {s} | {n} |" in text for s in filtering.SCENES for n in (1, 4))
    rows = filtering.measure((32, 18), scenes=("primitives",))
    assert all(math.isfinite(r[k]["psnr"]) for r in rows for k in ("filtered", "point"))
    # point sampling is a different image wherever the far checker lies within a footprint
    assert rows[0]["filtered"]["psnr"] != rows[0]["point"]["psnr"]
