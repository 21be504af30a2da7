"""``ompl-social bench``: VMD-RRT* against OMPL's planners (paper Table III) or throughput."""

from __future__ import annotations

import argparse

from ompl_social.cli.plan import MAX_TIME, add_backend_option, apply_backend
from ompl_social.ranges import SEED_MAX, integer, real

#: Most runs per planner: a million (at the 1 s default, eleven days per planner).
MAX_RUNS = 10**6


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ompl_social.experiments.benchmark import BENCH_PLANNERS

    p = sub.add_parser("bench", help="benchmark VMD-RRT* against OMPL's planners",
                       description="Run ompl.tools.Benchmark on start-to-OOP queries of the "
                       "scenarios; write DIR/<scenario>.log, DIR/<scenario>.db (Planner Arena) "
                       "and DIR/table.md (the paper's Table III layout with social columns). "
                       "With --throughput, measure VMD-RRT*'s iteration rate instead.")
    p.add_argument("--scenarios", nargs="+", metavar="NAME",
                   help="scenario files or built-in names (default: every built-in)")
    p.add_argument("--planners", nargs="+", metavar="NAME", default=list(BENCH_PLANNERS),
                   help=f"planners (default: {' '.join(BENCH_PLANNERS)})")
    p.add_argument("--runs", type=integer(1, MAX_RUNS), default=5,
                   help="runs per planner (default 5)")
    p.add_argument("--time", type=real(0, MAX_TIME, lo_open=True, unit="s"), default=1.0,
                   help=f"time per run in s, at most {MAX_TIME:g} (default 1)")
    p.add_argument("--seed", type=integer(0, SEED_MAX), default=1, help="OMPL seed (default 1)")
    p.add_argument("--out", metavar="DIR", help="output folder (required unless --throughput)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--throughput", action="store_true",
                   help="print VMDRRTstar's iterations/s over RRTstar's (C++ path-length "
                   "objective) and the median time to a first solution on default")
    add_backend_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    apply_backend(args)
    if args.throughput:
        from ompl_social.experiments.throughput import format_throughput, measure_throughput

        print(format_throughput(measure_throughput(time=max(args.time, 2.0), seed=args.seed,
                                                   backend=args.backend)))
        return 0
    if not args.out:
        raise ValueError("--out DIR is required (or use --throughput)")
    from ompl_social.experiments.benchmark import run_benchmark
    from ompl_social.scene.loader import builtin_scenarios

    scenarios = args.scenarios or list(builtin_scenarios())
    run_benchmark(scenarios, args.planners, runs=args.runs, time=args.time, out_dir=args.out,
                  seed=args.seed, progress=not args.no_progress)
    with open(f"{args.out}/table.md") as f:
        print(f.read(), end="")
    print(f"wrote {args.out}/table.md and one .log and .db per scenario")
    return 0
