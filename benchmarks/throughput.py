"""Throughput benchmark: VMDRRTstar's iterations/s over RRTstar's (C++ path-length objective).

Run: ``python benchmarks/throughput.py [TIME_S]`` (same as ``ompl-social bench --throughput``).
"""

import gc
import sys

from ompl_social.throughput import format_throughput, measure_throughput


def main() -> int:
    time = float(sys.argv[1]) if len(sys.argv) > 1 else 2.0
    print(format_throughput(measure_throughput(time=time)))
    gc.collect()
    return 0


if __name__ == "__main__":
    sys.exit(main())
