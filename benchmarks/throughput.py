"""Throughput benchmark: VMDRRTstar's iterations/s over RRTstar's (C++ path-length objective).

Run: ``python benchmarks/throughput.py [TIME_S [ROUNDS]] [--backend B]`` (defaults 2 s,
3 rounds, the native backend; same as ``ompl-social bench --throughput``). Each round
solves once with each planner (VMDRRTstar, RRTstar with OMPL's defaults, RRTstar and
InformedRRTstar with VMDRRTstar's settings, VMDRRTstar-uninformed) in alternating order.
"""

from __future__ import annotations

import argparse
import gc
import sys

from ompl_social.experiments.throughput import format_throughput, measure_throughput
from ompl_social.ranges import SEED_MAX, integer


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("time", nargs="?", type=float, default=2.0, metavar="TIME_S",
                   help="time budget per solve in s (default 2)")
    p.add_argument("rounds", nargs="?", type=int, default=3, metavar="ROUNDS",
                   help="rounds of the five planners (default 3)")
    p.add_argument("--seed", type=integer(0, SEED_MAX), default=0, help="OMPL seed (default 0)")
    p.add_argument("--first-seeds", type=int, default=21, metavar="N",
                   help="seeds of the time-to-first-solution medians (default 21)")
    p.add_argument("--backend", choices=("native", "python"), default=None,
                   help="OMPL callbacks in C++ (default when the native core loads) or Python")
    args = p.parse_args(argv)
    if not args.time > 0 or args.rounds < 1 or args.first_seeds < 1:
        p.error("TIME_S must be > 0, ROUNDS and --first-seeds >= 1")
    print(format_throughput(measure_throughput(time=args.time, seed=args.seed,
                                               first_seeds=args.first_seeds,
                                               rounds=args.rounds, backend=args.backend)))
    gc.collect()
    return 0


if __name__ == "__main__":
    sys.exit(main())
