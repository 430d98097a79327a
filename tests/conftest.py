"""Shared fixtures: one headless GL renderer per session, small scenes, the CLI runner."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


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
