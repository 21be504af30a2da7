"""The options every command spells the same way: one name, one meaning, one range.

=================  =====================================================================
``--at T``         scene time in s (moving people), in [0, ``SCENE_TIME_MAX``]
``--time S``       planning budget of each plan in s, in (0, ``PLAN_TIME_MAX``]
``--iterations N`` stop each plan after N iterations, in [1, ``ITERATIONS_MAX``]
``--seed N``       the seed, default 0, in [0, ``SEED_MAX``]
``--max-speed V``  the robot's speed limit in m/s, in (0, ``SPEED_MAX``]
``--workers N``    worker processes, in [1, ``WORKERS_MAX``] (default: CPUs, at most 4)
``--png FIG.png``  a figure, in any format matplotlib writes (by the extension)
``--json FILE``    the result as JSON (``-``: standard output)
``--out DIR``      the folder the command writes its files into (named in its help)
``--planner NAME`` one planner; ``--planners NAME...`` several
=================  =====================================================================

A file in one format is named by its format (``--png``, ``--gif``, ``--json``, ``--csv``,
``--yaml``, ``--mcap``); ``--out`` is always a folder. The ranges are in
:mod:`ompl_social.ranges`. Long commands draw a progress bar on a terminal only
(:func:`progress_bar`).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Callable, Iterator

from ompl_social.ranges import (
    ITERATIONS_MAX,
    PLAN_TIME_MAX,
    SCENE_TIME_MAX,
    SEED_MAX,
    SPEED_MAX,
    WORKERS_MAX,
    integer,
    real,
)


def add_at(p: argparse.ArgumentParser) -> None:
    """``--at T``: the scene time."""
    p.add_argument("--at", type=real(0, SCENE_TIME_MAX, unit="s"), default=0.0, metavar="T",
                   help="scene time in s (moving people), default 0")


def add_time(p: argparse.ArgumentParser, default: float, what: str = "each plan") -> None:
    """``--time S``: the planning budget."""
    p.add_argument("--time", type=real(0, PLAN_TIME_MAX, lo_open=True, unit="s"),
                   default=default, metavar="S",
                   help=f"planning budget of {what} in s, at most {PLAN_TIME_MAX:g} "
                   f"(default {default:g})")


def add_iterations(p: argparse.ArgumentParser, default: int | None, help: str) -> None:
    """``--iterations N``: stop each plan after N iterations."""
    p.add_argument("--iterations", type=integer(1, ITERATIONS_MAX), default=default,
                   metavar="N", help=help)


def add_seed(p: argparse.ArgumentParser, what: str) -> None:
    """``--seed N``: default 0, every seed up to ``SEED_MAX``."""
    p.add_argument("--seed", type=integer(0, SEED_MAX), default=0, metavar="N",
                   help=f"{what} (default 0)")


def add_max_speed(p: argparse.ArgumentParser, default: float, help: str = "") -> None:
    """``--max-speed V``: the robot's speed limit."""
    p.add_argument("--max-speed", type=real(0, SPEED_MAX, lo_open=True, unit="m/s"),
                   default=default, metavar="V",
                   help=f"robot speed limit in m/s (default {default:g}){help}")


def add_workers(p: argparse.ArgumentParser) -> None:
    """``--workers N``: worker processes (None: :func:`worker_count`)."""
    p.add_argument("--workers", type=integer(1, WORKERS_MAX), default=None, metavar="N",
                   help="worker processes (default: CPUs, at most 4)")


def worker_count(args: argparse.Namespace) -> int:
    """``--workers``, or its default: one a CPU, at most 4."""
    return int(args.workers) if args.workers else max(1, min(4, os.cpu_count() or 1))


def add_png(p: argparse.ArgumentParser, what: str) -> None:
    """``--png FIG.png``: a figure."""
    p.add_argument("--png", metavar="FIG.png", help=f"draw {what}; the format follows "
                   "the extension (png, pdf, svg, ...)")


def add_json(p: argparse.ArgumentParser, what: str) -> None:
    """``--json FILE``: the result as JSON, ``-`` for standard output."""
    p.add_argument("--json", metavar="FILE",
                   help=f"write {what} as JSON here ('-': standard output, the summary "
                   "then goes to standard error)")


def add_out(p: argparse.ArgumentParser, files: str, default: str | None = None) -> None:
    """``--out DIR``: the folder of the command's files (required without a default)."""
    p.add_argument("--out", metavar="DIR", default=default, required=default is None,
                   help=f"output folder: {files}"
                   + ("" if default is None else f" (default {default})"))


def add_backend(p: argparse.ArgumentParser) -> None:
    """``--backend native|python``: where the planner's OMPL callbacks run (same answers)."""
    p.add_argument("--backend", choices=("native", "python"), default=None,
                   help="OMPL callbacks (validity, motion check, VMD cost) in C++ (native, the "
                   "default when the native core loads) or in Python; same results")


def apply_backend(args: argparse.Namespace) -> None:
    """Make ``--backend`` the default of this process and of the workers it starts."""
    if getattr(args, "backend", None):
        os.environ["OMPL_SOCIAL_BACKEND"] = args.backend


@contextlib.contextmanager
def progress_bar(desc: str, unit: str) -> Iterator[Callable[[int, int], None]]:
    """A ``progress(done, total)`` callback that draws a bar on standard error when it is a
    terminal (redirected logs get no carriage-return noise); the bar closes with the block."""
    from tqdm import tqdm

    bar = tqdm(desc=desc, unit=unit, file=sys.stderr, dynamic_ncols=True, disable=None)

    def update(done: int, total: int) -> None:
        if bar.total != total:
            bar.total = total
        bar.update(done - bar.n)

    try:
        yield update
    finally:
        bar.close()
