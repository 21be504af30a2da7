"""Anytime quality: VMD cost of the returned path by time budget, VMD-RRT* against BITstar.

Run: ``python benchmarks/anytime.py [--budgets 0.05 0.1 0.25 0.5 1 2] [--seeds 5]
[--scenario default] [--to G6] [--backend native|python]``. For each budget and seed it
plans once from the robot to the group's OOP with each row's planner (``plan_path``, a
fresh OMPL set-up each time, the planning scene shared) and prints the mean VMD cost of
the returned paths (0.1 m integrals, the cost every planner is reported in), then the
mean wall time of one call (set-up, solve, simplification and cost report included). A run
without a path within its budget is left out of the mean and counted ("4/5 solved").

Rows: VMDRRTstar as returned; VMDRRTstar with ``simplify=True`` (VMD shortcuts and vertex
moves, ``ompl_social.planning.simplify``: its time is inside the wall time, not the
budget); BITstar (OMPL's, path length), as returned.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from ompl_social.planning import PlanFailure, PlanningScene, parse_goal, plan_path
from ompl_social.scene.analysis import analyse_scene
from ompl_social.scene.loader import load_scenario

ROWS = (("VMDRRTstar", "VMDRRTstar", False),
        ("VMDRRTstar + VMD simplification", "VMDRRTstar", True),
        ("BITstar", "BITstar", False))


def measure(scenario: str, to: str, budgets: list[float], seeds: int,
            backend: str | None) -> dict[str, dict[float, tuple[float, float, int, int]]]:
    """{row: {budget: (mean VMD cost of the solved runs, mean wall time of one call,
    runs solved, runs)}}."""
    sc = load_scenario(scenario)
    an = analyse_scene(sc)
    group, point = parse_goal(to, an.n_groups)
    scene = PlanningScene.from_analysis(an, target=group)
    out: dict[str, dict[float, tuple[float, float, int, int]]] = {r[0]: {} for r in ROWS}
    for t in budgets:
        for label, planner, simplify in ROWS:
            costs, walls = [], []
            for s in range(1, seeds + 1):
                t0 = time.perf_counter()
                try:
                    r = plan_path(scene, sc.robot_pose[:2], point, planner=planner, time=t,
                                  seed=s, simplify=simplify, backend=backend)
                    costs.append(r.cost)
                except PlanFailure:  # no path within the budget: left out of the mean
                    pass
                walls.append(time.perf_counter() - t0)
            out[label][t] = (statistics.mean(costs) if costs else float("nan"),
                             statistics.mean(walls), len(costs), seeds)
    return out


def _cell(v: tuple[float, float, int, int]) -> str:
    return f"{v[0]:.1f}" + ("" if v[2] == v[3] else f" ({v[2]}/{v[3]} solved)")


def table(res: dict[str, dict[float, tuple[float, float, int, int]]],
          budgets: list[float]) -> str:
    head = "| planner | " + " | ".join(f"{t:g} s" for t in budgets) + " |"
    lines = [head, "|---|" + "---|" * len(budgets)]
    for label, row in res.items():
        lines.append(f"| {label} | " + " | ".join(_cell(row[t]) for t in budgets) + " |")
    for label, row in res.items():
        lines.append(f"| wall time of one call, {label} | "
                     + " | ".join(f"{row[t][1]:.3f} s" for t in budgets) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--budgets", nargs="+", type=float,
                   default=[0.05, 0.1, 0.25, 0.5, 1.0, 2.0], metavar="S")
    p.add_argument("--seeds", type=int, default=5, help="seeds 1..N per budget (default 5)")
    p.add_argument("--scenario", default="default")
    p.add_argument("--to", default="G6", help="target group (default G6)")
    p.add_argument("--backend", choices=("native", "python"), default=None)
    args = p.parse_args(argv)
    if args.seeds < 1 or not all(t > 0 for t in args.budgets):
        p.error("--seeds must be >= 1 and every budget > 0")
    res = measure(args.scenario, args.to, args.budgets, args.seeds, args.backend)
    print(f"VMD cost of the returned path, {args.scenario}, robot -> {args.to}'s OOP, mean "
          f"over seeds 1..{args.seeds}:")
    print(table(res, args.budgets))
    return 0


if __name__ == "__main__":
    sys.exit(main())
