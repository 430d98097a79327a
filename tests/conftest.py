"""Shared fixtures: one headless GL renderer per session, small scenes, the CLI runner."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import settings

ROOT = Path(__file__).resolve().parents[1]

# Property tests are deterministic by default (`make test`, CI): derandomised, no example
# database, so a fresh clone runs exactly the examples every other run does. The "random"
# profile draws new examples each run and remembers failures in .hypothesis/ (opt in with
# HYPOTHESIS_PROFILE=random; `make test-random` does); a failure it finds becomes an explicit
# @example on the test.
settings.register_profile("deterministic", derandomize=True, database=None, print_blob=True)
settings.register_profile("random", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))

# A test that cannot run for want of something the project installs (make venv: OpenVDB in the bpy
# wheel, scikit-image, Node.js, openjd-cli) skips with a reason that starts "missing:". Where
# SDF_TEST_STRICT=1 (CI: .ci/run) such a skip fails instead, so a dependency that went missing is
# a red run, not a quiet one. Skips for what a Blender version cannot do (draw in background mode)
# say so otherwise and stay skips. Every run lists its skips and their reasons (-rs, pytest.ini).
MISSING = "missing:"
STRICT = os.environ.get("SDF_TEST_STRICT") == "1"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if STRICT and report.skipped:
        reason = str(report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr)
        if reason.startswith("Skipped: "):
            reason = reason[len("Skipped: "):]
        if reason.startswith(MISSING):
            report.outcome = "failed"
            report.longrepr = f"{reason} (SDF_TEST_STRICT=1: a dependency the project installs is missing)"


@pytest.fixture(scope="session")
def renderer():
    from addon.gpu.renderer import Renderer
    r = Renderer()
    yield r
    r.release()


@pytest.fixture(scope="session")
def cli():
    """Run `python -m addon ARGS` in a subprocess; returns CompletedProcess."""
    def run(*args, timeout=300):
        env = dict(os.environ, PYTHONPATH=str(ROOT))
        return subprocess.run([sys.executable, "-m", "addon", *map(str, args)], cwd=ROOT, env=env,
                              capture_output=True, text=True, timeout=timeout)
    return run
