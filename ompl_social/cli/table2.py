"""``ompl-social table2``: the paper's Table II (r_rob x social scenario), measured here."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable

from ompl_social.cli.cruise import MAX_R_ROB, add_cruise_options, options_from_args
from ompl_social.cli.plan import add_backend_option, apply_backend
from ompl_social.errors import OmplSocialError
from ompl_social.ranges import SEED_MAX, integer, real

#: Upper bounds of the table options: a million cruises per cell, 256 worker processes
#: (as ``crowd --workers``). Seeds run SEED..SEED+TRIALS-1, so SEED + TRIALS - 1 must stay
#: at most ``SEED_MAX`` (checked in :func:`check_common`).
MAX_TRIALS, MAX_WORKERS = 10**6, 256


def add_table_options(p: argparse.ArgumentParser) -> None:
    """``--trials``, ``--workers`` and ``--seed``, shared by table2 and table3."""
    p.add_argument("--trials", type=integer(1, MAX_TRIALS), default=10,
                   help="cruises per cell (default 10)")
    p.add_argument("--workers", type=integer(1, MAX_WORKERS), default=None,
                   help="worker processes (default: CPUs, at most 4)")
    p.add_argument("--seed", type=integer(0, SEED_MAX), default=0,
                   help="first seed (default 0)")


def r_rob_type() -> Callable[[str], float]:
    """The ``type=`` of ``--r-rob``: a radius in (0, MAX_R_ROB] m, as ``cruise --r-rob``."""
    return real(0, MAX_R_ROB, lo_open=True, unit="m")


def register(sub: argparse._SubParsersAction) -> None:
    from ompl_social.experiments.tables import TABLE2_R_ROB, TABLE2_SCENARIOS

    p = sub.add_parser("table2", help="sweep r_rob over the Table II scenarios",
                       description="Cruise every scenario at every motion-space radius "
                       "TRIALS times (seeds SEED..SEED+TRIALS-1) and write DIR/table2.md "
                       "(paper layout) and DIR/table2.csv (every trial).")
    add_table_options(p)
    p.add_argument("--scenarios", nargs="+", default=list(TABLE2_SCENARIOS),
                   metavar="SCENARIO", help=f"default: {' '.join(TABLE2_SCENARIOS)}")
    p.add_argument("--r-rob", nargs="+", type=r_rob_type(), default=list(TABLE2_R_ROB),
                   metavar="R", help=f"radii in m (default: {' '.join(map(str, TABLE2_R_ROB))})")
    add_cruise_options(p)
    p.add_argument("--out", metavar="DIR", required=True, help="output folder")
    add_backend_option(p)
    p.set_defaults(func=run)


def check_common(args: argparse.Namespace) -> int:
    from ompl_social.experiments.tables import default_workers

    if args.trials < 1:
        raise OmplSocialError(f"--trials must be >= 1, got {args.trials}")
    if args.seed + args.trials - 1 > SEED_MAX:
        raise OmplSocialError(f"--seed {args.seed} with --trials {args.trials}: the last seed, "
                              f"SEED + TRIALS - 1, must be at most {SEED_MAX}")
    workers = default_workers() if args.workers is None else args.workers
    if workers < 1:
        raise OmplSocialError(f"--workers must be >= 1, got {workers}")
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise OmplSocialError(f"--out {args.out} exists and is not a directory")
    return workers


def progress_bar(total: int, desc: str) -> tuple[Callable[[int, int], None], Callable[[], None]]:
    from tqdm import tqdm

    # on a terminal only: redirected logs get no carriage-return noise
    bar = tqdm(total=total, desc=desc, unit="cruise", file=sys.stderr, dynamic_ncols=True,
               disable=None)

    def update(done: int, _total: int) -> None:
        bar.update(done - bar.n)

    return update, bar.close


def write_outputs(out: str, stem: str, md: str, csv_text: str, header: str) -> None:
    try:
        os.makedirs(out, exist_ok=True)
        with open(os.path.join(out, f"{stem}.md"), "w", encoding="utf-8") as f:
            f.write(header + "\n\n" + md)
        with open(os.path.join(out, f"{stem}.csv"), "w", encoding="utf-8") as f:
            f.write(csv_text)
    except OSError as exc:
        raise OmplSocialError(f"cannot write to {out}: {exc.strerror}") from None


def run(args: argparse.Namespace) -> int:
    from ompl_social.experiments.tables import table2, table2_markdown, trials_csv
    from ompl_social.planning import resolve_planner_name
    from ompl_social.scene.loader import load_scenario

    workers = check_common(args)
    apply_backend(args)
    for s in args.scenarios:
        load_scenario(s)  # fail fast, one line, before any worker starts
    opts = options_from_args(args, planner=resolve_planner_name(args.planner))
    total = args.trials * len(args.scenarios) * len(args.r_rob)
    update, close = progress_bar(total, "table2")
    try:
        trials = table2(args.scenarios, args.r_rob, args.trials, opts, workers, update)
    finally:
        close()
    md = table2_markdown(trials)
    header = (f"Table II, measured: {args.trials} cruises per cell, planner {opts.planner}, "
              f"{opts.plan_iterations or opts.plan_time} "
              f"{'iterations' if opts.plan_iterations else 's'} per plan, seeds "
              f"{args.seed}..{args.seed + args.trials - 1}. Planning time is the wall time of "
              "all planner calls of one cruise.")
    write_outputs(args.out, "table2", md, trials_csv(trials), header)
    print(md)
    print(f"wrote {os.path.join(args.out, 'table2.md')} and table2.csv")
    return 0
