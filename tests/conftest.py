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
