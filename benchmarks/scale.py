"""Scale benchmark: perception and planning cost against the number of people.

Run: ``python benchmarks/scale.py [N ...]`` (default 10 100 300 1000). For each N it builds the
seeded plaza of :func:`ompl_social.scene.plaza.plaza` (about one person per 12 m^2, robot in a
corner) and times

* ``cluster_groups`` on everyone,
* ``ProxemicsField.at`` on 1e5 random points of the map (the scene field V_gC),
* ``analyse_scene`` (groups, OOPs, gaze spaces),
* ``plan(scene, farthest group, time=T)`` as one wall-clock call (perception, planning scene,
  cost tables and the planner's budget T),

then, in a second untimed pass, the peak memory traced by ``tracemalloc`` during
``analyse_scene`` + ``plan``. The same row is printed for the busiest frame of the street
recording ``data/eth_ucy_zara01.csv`` (``--no-street`` leaves it out). Times are medians over
``--repeats`` runs (1 for N > 100); ``--plan-max N`` skips the plan above N people;
``--tail`` sets the field's truncation (default that of ``analyse_scene``; 0: the full sum).
"""

from __future__ import annotations

import argparse
import gc
import math
import statistics
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ompl_social.model.grouping import cluster_groups
from ompl_social.model.proxemics import DEFAULT_TAIL
from ompl_social.planning import PlanFailure, plan
from ompl_social.scene.analysis import SceneAnalysis, analyse_scene
from ompl_social.scene.crowd import read_recording
from ompl_social.scene.plaza import plaza
from ompl_social.scene.scenario import Robot, Scenario

STREET = Path(__file__).resolve().parents[1] / "data" / "eth_ucy_zara01.csv"


def _timed(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    times = []
    out = None
    for _ in range(repeats):
        gc.collect()
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def groups_by_distance(an: SceneAnalysis) -> list[int]:
    """Labels of the groups that have an OOP, farthest centroid from the robot first."""
    robot = an.scenario.robot_pose[:2]
    dist = {k: float(np.linalg.norm(an.poses[an.members(k), :2].mean(axis=0) - robot))
            for k, cands in enumerate(an.oops) if cands}
    return sorted(dist, key=lambda k: -dist[k])


def reachable_goal(sc: Scenario, an: SceneAnalysis, plan_time: float) -> int:
    """The farthest group the planner reaches within ``plan_time`` (seed 1), or -1.

    In a dense plaza gaze spaces can wall a group off; the next farthest is tried then.
    """
    for k in groups_by_distance(an)[:10]:
        try:
            plan(sc, k, time=plan_time, seed=1, analysis=an)
        except PlanFailure:
            continue
        return k
    return -1


def street_scene() -> Scenario:
    """The busiest frame of the street recording, robot in the map's lower-left corner."""
    rec = read_recording(STREET)
    times = sorted({float(t) for tr in rec.tracks for t in tr.t})
    busiest = max(times, key=lambda t: len(rec.present_ids(t)))
    b = rec.bounds
    return rec.scenario_at(busiest, robot=Robot(b[0] + 1.0, b[1] + 1.0))


def measure(sc: Scenario, *, plan_time: float, repeats: int, do_plan: bool,
            points: int = 100_000, tail: float | None = DEFAULT_TAIL) -> dict[str, Any]:
    """One row of the table for scenario ``sc`` (times in s, memory in MB).

    ``tail`` is the field's truncation (``analyse_scene(tail=)``); the plan's wall clock
    covers ``analyse_scene`` and ``plan`` on its analysis, as ``plan(scenario, ...)`` does.
    """
    poses, vel = sc.poses(), sc.velocities()
    xmin, ymin, xmax, ymax = sc.bounds
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(xmin, xmax, points), rng.uniform(ymin, ymax, points)])
    row: dict[str, Any] = {"name": sc.name, "people": len(poses),
                           "map": f"{xmax - xmin:.0f} x {ymax - ymin:.0f} m"}
    row["cluster"], _ = _timed(lambda: cluster_groups(poses, sc.params, velocities=vel),
                               repeats)
    an = analyse_scene(sc, tail=tail)
    row["field"], _ = _timed(lambda: an.field.at(pts), repeats)
    row["analyse"], an = _timed(lambda: analyse_scene(sc, tail=tail), repeats)
    row["groups"] = an.n_groups
    goal = reachable_goal(sc, an, plan_time) if do_plan else -1
    row["plan"] = math.nan
    row["iterations"] = 0
    if do_plan and goal >= 0:
        def query() -> Any:
            try:
                return plan(sc, goal, time=plan_time, seed=1,
                            analysis=analyse_scene(sc, tail=tail))
            except PlanFailure:  # reached once within T, not this time: still timed
                return None
        row["plan"], res = _timed(query, repeats)
        row["iterations"] = res.iterations if res is not None else "no path"
    gc.collect()
    tracemalloc.start()
    a2 = analyse_scene(sc, tail=tail)
    if goal >= 0:
        try:  # tracemalloc slows the planner: a miss here still allocated the tables
            plan(sc, goal, time=plan_time, seed=1, analysis=a2)
        except PlanFailure:
            pass
    row["peak_mb"] = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    return row


def format_rows(rows: list[dict[str, Any]], plan_time: float) -> str:
    head = (f"| scene | people | groups | map | cluster_groups | ProxemicsField.at, 1e5 points | "
            f"analyse_scene | plan(time={plan_time:g}) wall clock | iterations | peak MB |")
    lines = [head, "|" + "---|" * 10]
    for r in rows:
        plan_s = "-" if math.isnan(r["plan"]) else f"{r['plan']:.2f} s"
        lines.append(f"| {r['name']} | {r['people']} | {r['groups']} | {r['map']} | "
                     f"{1e3 * r['cluster']:.1f} ms | {r['field']:.3f} s | "
                     f"{1e3 * r['analyse']:.0f} ms | {plan_s} | {r['iterations']} | "
                     f"{r['peak_mb']:.0f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("people", nargs="*", type=int, default=[10, 100, 300, 1000], metavar="N",
                   help="plaza sizes (default 10 100 300 1000)")
    p.add_argument("--time", type=float, default=0.5, help="planner budget T in s (0.5)")
    p.add_argument("--repeats", type=int, default=3, help="runs per figure for N <= 100 (3)")
    p.add_argument("--plan-max", type=int, default=300, metavar="N",
                   help="plan only up to N people (default 300)")
    p.add_argument("--seed", type=int, default=0, help="plaza seed (default 0)")
    p.add_argument("--no-street", action="store_true", help="leave out the street recording")
    p.add_argument("--tail", type=float, default=DEFAULT_TAIL,
                   help=f"field truncation, 0 for the full sum (default {DEFAULT_TAIL:g})")
    args = p.parse_args(argv)
    if not args.time > 0 or args.repeats < 1 or any(n < 1 for n in args.people):
        p.error("--time must be > 0, --repeats and N >= 1")
    if not 0 <= args.tail < 1:
        p.error("--tail must be in [0, 1)")
    tail = args.tail or None
    rows = []
    for n in args.people:
        sc = plaza(n, seed=args.seed)
        rows.append(measure(sc, plan_time=args.time, repeats=args.repeats if n <= 100 else 1,
                            do_plan=n <= args.plan_max, tail=tail))
        print(format_rows(rows[-1:], args.time).splitlines()[-1], flush=True)
    if not args.no_street:
        sc = street_scene()
        rows.append(measure(sc, plan_time=args.time, repeats=args.repeats, do_plan=True,
                            tail=tail))
    print()
    print(format_rows(rows, args.time))
    gc.collect()
    return 0


if __name__ == "__main__":
    sys.exit(main())
