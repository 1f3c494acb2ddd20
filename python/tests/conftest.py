"""Shared paths of the Python tests: they run against a checkout (maps, scenarios, models)."""

import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CORRIDOR = ROOT / "configs" / "scenarios" / "corridor.toml"
MODELS = ROOT / "models"


def cargo(*args, stdin=None):
    """Runs ``cargo ARGS`` in the checkout (honouring CARGO_TARGET_DIR); returns stdout."""
    done = subprocess.run(["cargo", *args], cwd=ROOT, input=stdin, capture_output=True,
                          text=True, env=dict(os.environ))
    if done.returncode != 0:
        raise RuntimeError(f"cargo {' '.join(args)} failed:\n{done.stderr[-3000:]}")
    return done.stdout


@pytest.fixture(scope="session")
def root():
    return ROOT
