"""Path irregularity of cruises with and without simplified / warm-started re-plans.

Why: the cruise figure of ``default`` showed loops where the target changes.
Irregularity (rad/m) = sum of the absolute heading changes along the executed robot path
(headings of its successive non-zero steps, turns in place excluded) divided by its
length. For each scenario and seed it runs the cruise (VMD-RRT*, default budgets: 0.1 s,
stop 0.01 s after the first solution; ``--iterations N`` for machine-independent budgets)
with four planner settings and prints mean +- std over the seeds, plus success, path length
and the whole-cruise planning time.

    python benchmarks/irregularity.py [--scenarios default fig14 sta6_dyn1] [--seeds 0 1 2 3 4]
                                      [--iterations N]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

import numpy as np
from numpy.typing import NDArray

from ompl_social.cruising import CruiseOptions, cruise
from ompl_social.cruising.path_planner import planner_from_options
from ompl_social.scene.loader import load_scenario

#: (label, simplify, warm_start)
VARIANTS = (("plain", False, False), ("simplify", True, False), ("warm", False, True),
            ("simplify+warm", True, True))


def irregularity(xy: NDArray[np.float64], min_step: float = 1e-6) -> float:
    """Sum of |heading change| over the path's steps longer than ``min_step``, per metre."""
    d = np.diff(np.asarray(xy, dtype=float).reshape(-1, 2), axis=0)
    step = np.hypot(d[:, 0], d[:, 1])
    d, step = d[step > min_step], step[step > min_step]
    if step.sum() <= 0.0:
        return 0.0
    h = np.arctan2(d[:, 1], d[:, 0])
    dh = np.angle(np.exp(1j * np.diff(h)))
    return float(np.abs(dh).sum() / step.sum())


def run(scenario: str, seed: int, simplify: bool, warm: bool,
        iterations: int | None) -> tuple[bool, float, float, float, int]:
    """(success, irregularity, path length, planning time, warm-kept plans) of one cruise."""
    opts = CruiseOptions(seed=seed, simplify=simplify, warm_start=warm)
    if iterations is not None:
        opts = dataclasses.replace(opts, plan_iterations=iterations, plan_time=5.0)
    planner = planner_from_options(opts)
    res = cruise(load_scenario(scenario), options=opts, planner=planner)
    return (res.success, irregularity(res.robot[:, :2]), res.path_length, res.planning_time,
            planner.warm_kept)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", nargs="+", default=["default", "fig14", "sta6_dyn1"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    ap.add_argument("--iterations", type=int, default=None)
    a = ap.parse_args(argv)
    print("| scenario | re-plans | success | irregularity rad/m | path m | planning s | "
          "warm kept |")
    print("|---|---|---|---|---|---|---|")
    for sc in a.scenarios:
        for label, simp, warm in VARIANTS:
            rows = np.array([run(sc, s, simp, warm, a.iterations) for s in a.seeds], dtype=float)
            ok, irr, length, plan_t, kept = rows.T
            print(f"| {sc} | {label} | {int(ok.sum())}/{len(ok)} | {irr.mean():.3f} ± "
                  f"{irr.std():.3f} | {length.mean():.1f} ± {length.std():.1f} | "
                  f"{np.median(plan_t):.2f} | {kept.mean():.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
