"""Paths and helpers shared by the test modules (imported by name: ``from support import``).

Kept out of ``conftest.py`` because a second ``conftest`` (tests/ros2) would shadow its
module name.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
#: The labelled recordings (data/README.md), inside the repository.
DATA = REPO / "data"


def space_information(bounds: tuple[float, float, float, float]) -> tuple[Any, Any]:
    """An OMPL plane ``(x0, y0, x1, y1)``: its RealVectorStateSpace and a SpaceInformation on
    it (keep the space while the SpaceInformation is used)."""
    from ompl import base as ob

    space = ob.RealVectorStateSpace(2)
    box = ob.RealVectorBounds(2)
    for axis in (0, 1):
        box.setLow(axis, float(bounds[axis]))
        box.setHigh(axis, float(bounds[axis + 2]))
    space.setBounds(box)
    return space, ob.SpaceInformation(space)


def plan_outcome(query: Callable[[], Any]) -> tuple[Any, ...]:
    """What a planning query did, to compare two runs of it: the path, cost, iterations and
    vertices it returned, or the status and message of the PlanFailure it raised.

    Whether a seed finds a hard goal within its iteration budget is a matter of the
    machine's rounding (a plan is chaotic in its inputs); two runs that must agree (the
    native and Python backends, an eager and a lazy cost grid) must agree on whichever
    outcome it is.
    """
    from ompl_social.planning import PlanFailure

    try:
        res = query()
    except PlanFailure as err:
        return ("no path", err.status, str(err))
    return ("path", res.path.tolist(), res.cost, res.iterations, res.vertices)


def run_cli(
    *args: str, cwd: Path | None = None, timeout: float = 300
) -> subprocess.CompletedProcess:
    """Run ``ompl-social ARGS`` in a fresh interpreter, capturing output."""
    return subprocess.run([sys.executable, "-m", "ompl_social", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=timeout)
