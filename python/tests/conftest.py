"""Shared fixtures: the repository's test data and the `phasma` command the CLI comparisons run."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DUMPS = REPO / "tests" / "data" / "phantom-dumps"


def _find_cli():
    candidates = []
    if os.environ.get("PHASMA_BIN"):
        candidates.append(Path(os.environ["PHASMA_BIN"]))
    if os.environ.get("CARGO_TARGET_DIR"):
        candidates.append(Path(os.environ["CARGO_TARGET_DIR"]) / "release" / "phasma")
    candidates.append(REPO / "target" / "release" / "phasma")
    found = shutil.which("phasma")
    if found:
        candidates.append(Path(found))
    return next((c for c in candidates if c.is_file()), None)


@pytest.fixture(scope="session")
def cli():
    """Runs `phasma ARGS` (the CLI the Python results must match); fails, not skips, without it."""
    exe = _find_cli()
    if exe is None:
        pytest.fail(
            "the phasma command was not found: build it (cargo build --release) or set PHASMA_BIN"
        )

    def call(*args, cwd=None):
        done = subprocess.run(
            [str(exe), *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=600
        )
        assert done.returncode == 0, f"phasma {' '.join(map(str, args))}: {done.stderr}"
        return done.stdout

    return call


@pytest.fixture(scope="session")
def dumps():
    return DUMPS
