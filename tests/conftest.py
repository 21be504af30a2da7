"""Shared fixtures. The labelled data live in ../shared/data beside the repository."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def data_dir() -> Path:
    env = os.environ.get("OMPL_SOCIAL_DATA")
    return Path(env) if env else REPO.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    d = data_dir()
    assert d.is_dir(), f"labelled data not found at {d} (set OMPL_SOCIAL_DATA)"
    return d


def run_cli(
    *args: str, cwd: Path | None = None, timeout: float = 300
) -> subprocess.CompletedProcess:
    """Run ``ompl-social ARGS`` in a fresh interpreter, capturing output."""
    return subprocess.run([sys.executable, "-m", "ompl_social", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=timeout)


@pytest.fixture
def cli():
    return run_cli
