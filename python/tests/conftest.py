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


def release_build():
    """The folder of the workspace's release build (``cargo build --release --workspace
    --bins --examples``, a no-op after ``cargo test --workspace --release``, whose
    compiled dependencies it shares)."""
    cargo("build", "-q", "--release", "--workspace", "--bins", "--examples")
    return Path(os.environ.get("CARGO_TARGET_DIR", str(ROOT / "target"))) / "release"


@pytest.fixture(scope="session")
def root():
    return ROOT
