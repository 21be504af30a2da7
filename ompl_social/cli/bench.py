"""``ompl-social bench``: VMD-RRT* against OMPL's planners (paper Table III) or throughput."""

from __future__ import annotations

import argparse
import os

from ompl_social.cli.common import (
    add_backend,
    add_seed,
    add_time,
    apply_backend,
    progress_bar,
)
from ompl_social.ranges import integer

#: Most runs per planner: a million (at the 1 s default, eleven days per planner).
MAX_RUNS = 10**6


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ompl_social.experiments.benchmark import BENCH_PLANNERS

    p = sub.add_parser("bench", help="benchmark VMD-RRT* against OMPL's planners",
                       description="Run ompl.tools.Benchmark on start-to-OOP queries of the "
                       "scenarios; write DIR/<scenario>.log, DIR/<scenario>.db (Planner Arena) "
                       "and DIR/table.md (the paper's Table III layout with social columns). "
                       "With --throughput, measure VMD-RRT*'s iteration rate instead.")
    p.add_argument("--scenarios", nargs="+", metavar="SCENARIO",
                   help="scenario files or built-in names (default: every built-in)")
    p.add_argument("--planners", nargs="+", metavar="NAME", default=list(BENCH_PLANNERS),
                   help=f"planners (default: {' '.join(BENCH_PLANNERS)})")
    p.add_argument("--runs", type=integer(1, MAX_RUNS), default=5, metavar="N",
                   help="runs per planner (default 5)")
    add_time(p, 1.0, "each run")
    add_seed(p, "OMPL seed")
    p.add_argument("--out", metavar="DIR",
                   help="output folder: <scenario>.log, <scenario>.db and table.md (required "
                   "unless --throughput)")
    p.add_argument("--throughput", action="store_true",
                   help="print VMDRRTstar's iterations/s over RRTstar's (C++ path-length "
                   "objective) and the median time to a first solution on default")
    add_backend(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_social.errors import OmplSocialError
    from ompl_social.outputs import Outputs

    apply_backend(args)
    if args.throughput:
        from ompl_social.experiments.throughput import format_throughput, measure_throughput

        print(format_throughput(measure_throughput(time=max(args.time, 2.0), seed=args.seed,
                                                   backend=args.backend)))
        return 0
    if not args.out:
        raise OmplSocialError("--out DIR is required (or use --throughput)")
    from ompl_social.experiments.benchmark import run_benchmark
    from ompl_social.scene.loader import builtin_scenarios

    scenarios = args.scenarios or list(builtin_scenarios())
    Outputs(scenarios).folder("--out", args.out)
    with progress_bar("bench", "run") as update:
        run_benchmark(scenarios, args.planners, runs=args.runs, time=args.time,
                      out_dir=args.out, seed=args.seed, progress=update)
    with open(os.path.join(args.out, "table.md")) as f:
        print(f.read(), end="")
    print(f"wrote {os.path.join(args.out, 'table.md')} and one .log and .db per scenario")
    return 0
