"""Shared fixtures. The labelled recordings live in ``data/`` at the repository root."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
#: The labelled recordings (data/README.md), inside the repository.
DATA = REPO / "data"


def run_cli(
    *args: str, cwd: Path | None = None, timeout: float = 300
) -> subprocess.CompletedProcess:
    """Run ``ompl-social ARGS`` in a fresh interpreter, capturing output."""
    return subprocess.run([sys.executable, "-m", "ompl_social", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=timeout)


@pytest.fixture
def cli():
    return run_cli
