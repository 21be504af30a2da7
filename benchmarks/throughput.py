"""Throughput benchmark: VMDRRTstar's iterations/s over RRTstar's (C++ path-length objective).

Run: ``python benchmarks/throughput.py [TIME_S [ROUNDS]]`` (defaults 2 s, 3 rounds; same as
``ompl-social bench --throughput``). Each round solves once with each planner (VMDRRTstar,
RRTstar with OMPL's defaults, RRTstar with VMDRRTstar's settings) in alternating order.
"""

import gc
import sys

from ompl_social.experiments.throughput import format_throughput, measure_throughput


def main() -> int:
    time = float(sys.argv[1]) if len(sys.argv) > 1 else 2.0
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    print(format_throughput(measure_throughput(time=time, rounds=rounds)))
    gc.collect()
    return 0


if __name__ == "__main__":
    sys.exit(main())
