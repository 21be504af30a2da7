"""Paths and helpers shared by the test modules (imported by name: ``from support import``).

Kept out of ``conftest.py`` because a second ``conftest`` (tests/ros2) would shadow its
module name.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: The labelled recordings (data/README.md), inside the repository.
DATA = REPO / "data"


def run_cli(
    *args: str, cwd: Path | None = None, timeout: float = 300
) -> subprocess.CompletedProcess:
    """Run ``ompl-social ARGS`` in a fresh interpreter, capturing output."""
    return subprocess.run([sys.executable, "-m", "ompl_social", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=timeout)
