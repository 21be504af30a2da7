"""Narrow places (the paper's "further work"): does VMD-RRT* find a valid way through within 1 s?

Run: ``python benchmarks/narrow.py [TIME_S [SEEDS]]`` (defaults 1 s, seeds 0-9). For each
query (the built-in ``corridor`` robot -> G2 past the pair in the 1.6 m corridor;
``doorway`` robot -> G1 and G2 through the 1 m door; the pair across the corridor of
tests/data/corridor_blocked.yaml, from its west OOP to the far pair, where no way exists)
it plans with each seed and prints how many plans were found (exact solution within the
budget), how many of those are valid by an independent check (plain geometry at 5 mm: the
robot's disc inside the map, off the obstacles, every person's personal disc and every
non-target gaze space), the median / max wall time of a plan stopped at its first solution
(``improve_time=0``, same seed) and of the whole budgeted solve. The blocked query plans on
the scene the cruise would use there (gaze spaces relaxed to the robot's centre,
:func:`~ompl_social.cruising.path_planner.relax_gaze`). ``sealed`` is the grid proof of
:class:`~ompl_social.cruising.blocking.Reachability` that no path exists at all. Time
budgets make the figures depend on the machine's load.
"""

from __future__ import annotations

import argparse
import gc
import sys
import time as _time
from pathlib import Path

import numpy as np

from ompl_social.cruising.blocking import Reachability
from ompl_social.cruising.path_planner import relax_gaze
from ompl_social.errors import PlanningError
from ompl_social.experiments.audit import path_violations
from ompl_social.objectives.backend import resolve_backend
from ompl_social.planning import PlanningScene, plan_path
from ompl_social.scene.analysis import SceneAnalysis, analyse_scene
from ompl_social.scene.loader import load_scenario

BLOCKED = Path(__file__).resolve().parents[1] / "tests" / "data" / "corridor_blocked.yaml"


def queries() -> list[tuple[str, SceneAnalysis, int, np.ndarray]]:
    """(label, analysis, target group, start) of every query."""
    out = []
    corridor = analyse_scene(load_scenario("corridor"))
    out.append(("corridor robot -> G2", corridor, 1, corridor.scenario.robot_pose[:2]))
    doorway = analyse_scene(load_scenario("doorway"))
    for k in (0, 1):
        out.append((f"doorway robot -> G{k + 1}", doorway, k, doorway.scenario.robot_pose[:2]))
    blocked = analyse_scene(load_scenario(BLOCKED))
    west = blocked.oops[0][0].position
    relaxed = relax_gaze(blocked, west, blocked.scenario.robot.radius, 1, every=True)
    out.append(("corridor_blocked G1's OOP -> G2", relaxed, 1, west))
    return out


def run(label: str, an: SceneAnalysis, target: int, start: np.ndarray, budget: float,
        seeds: range, backend: str) -> str:
    goal = an.oops[target][0].position
    t0 = _time.perf_counter()
    sealed = Reachability(an, target, start).sealed(goal)
    proof = _time.perf_counter() - t0
    scene = PlanningScene.from_analysis(an, target=target)
    found = valid = 0
    first, solve = [], []
    for seed in seeds:
        t0 = _time.perf_counter()
        try:
            plan_path(scene, start, goal, time=budget, seed=seed, improve_time=0.0,
                      backend=backend)
            first.append(_time.perf_counter() - t0)
        except PlanningError:
            pass
        t0 = _time.perf_counter()
        try:
            res = plan_path(scene, start, goal, time=budget, seed=seed, backend=backend)
        except PlanningError:
            solve.append(_time.perf_counter() - t0)
            continue
        solve.append(_time.perf_counter() - t0)
        found += 1
        valid += not path_violations(an, target, res.path)
    f = f"{np.median(first):.4f} / {max(first):.4f}" if first else "-"
    return (f"| {label} | {'yes' if sealed else 'no'} ({proof * 1e3:.0f} ms) | "
            f"{found}/{len(seeds)} | {valid}/{len(seeds)} | {f} | "
            f"{np.median(solve):.2f} / {max(solve):.2f} |")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("time", nargs="?", type=float, default=1.0, metavar="TIME_S",
                   help="time budget per plan in s (default 1)")
    p.add_argument("seeds", nargs="?", type=int, default=10, metavar="SEEDS",
                   help="seeds 0..SEEDS-1 (default 10)")
    p.add_argument("--backend", choices=("native", "python"), default=None,
                   help="objective and validity callbacks (default: native when it loads)")
    args = p.parse_args(argv)
    if not args.time > 0 or args.seeds < 1:
        p.error("TIME_S must be > 0 and SEEDS >= 1")
    backend = resolve_backend(args.backend)
    print(f"VMD-RRT* ({backend} backend), time budget {args.time:g} s, "
          f"seeds 0-{args.seeds - 1}")
    print("| query | sealed (proof time) | found | valid | to a first solution s, median / "
          "max | solve s, median / max |")
    print("|---|---|---|---|---|---|")
    for q in queries():
        print(run(*q, args.time, range(args.seeds), backend), flush=True)
    gc.collect()
    return 0


if __name__ == "__main__":
    sys.exit(main())
