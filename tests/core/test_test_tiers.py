"""The test tiers say what ran (issue 27, item 6): skips print their reasons, and with
SDF_TEST_STRICT=1 (CI) a test skipped for a dependency the project installs ("missing: ...")
fails, while a skip for what a version cannot do stays a skip."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

PROBE = '''
import pytest

def test_needs_something_missing():
    pytest.skip("missing: frobnicator (make venv installs it)")

def test_cannot_on_this_version():
    pytest.skip("this Blender cannot draw in background mode")
'''


def _run(tmp_path, strict):
    probe = tmp_path / "test_probe.py"
    probe.write_text(PROBE)
    env = dict(os.environ, PYTHONPATH=str(ROOT), SDF_TEST_STRICT="1" if strict else "0")
    return subprocess.run([sys.executable, "-m", "pytest", "-c", str(ROOT / "pytest.ini"), "--rootdir", str(ROOT),
                           "-p", "tests.conftest", str(probe)], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=300)


def test_skips_print_their_reasons_and_strict_runs_fail_on_a_missing_dependency(tmp_path):
    loose = _run(tmp_path, strict=False)
    assert loose.returncode == 0, loose.stdout + loose.stderr
    assert "missing: frobnicator" in loose.stdout and "cannot draw in background mode" in loose.stdout   # (-rs)
    strict = _run(tmp_path, strict=True)
    assert strict.returncode == 1, strict.stdout + strict.stderr
    assert "1 failed, 1 skipped" in strict.stdout and "SDF_TEST_STRICT=1" in strict.stdout


def test_ci_runs_the_readmes_test_command_strictly():
    run = (ROOT / ".ci" / "run").read_text()
    assert "SDF_TEST_STRICT=1 make test" in run
    assert "make test-fast" in (ROOT / "README.md").read_text()
