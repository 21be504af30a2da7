"""``ompl-social table2``: the paper's Table II (r_rob x social scenario), measured here.

Also the part table2 and table3 share: their options (:func:`add_table_options`), the
checks before any cruise runs (:func:`prepare`) and the end of a run (:func:`finish`).
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from ompl_social.cli.common import (
    add_backend,
    add_out,
    add_seed,
    add_workers,
    apply_backend,
    progress_bar,
    worker_count,
)
from ompl_social.cli.cruise import add_cruise_options, options_from_args, r_rob_type
from ompl_social.errors import OmplSocialError
from ompl_social.ranges import SEED_MAX, integer

if TYPE_CHECKING:
    from ompl_social.cruising import CruiseOptions
    from ompl_social.experiments.tables import Trial

#: Most cruises per cell: a million. Seeds run SEED..SEED+TRIALS-1, so SEED + TRIALS - 1
#: must stay at most ``SEED_MAX`` (checked in :func:`prepare`).
MAX_TRIALS = 10**6


def add_table_options(p: argparse.ArgumentParser, stem: str) -> None:
    """``--trials``, ``--workers``, ``--seed``, the cruise options, ``--out`` and
    ``--backend``: table2's and table3's."""
    p.add_argument("--trials", type=integer(1, MAX_TRIALS), default=10, metavar="N",
                   help="cruises per cell (default 10)")
    add_workers(p)
    add_seed(p, "first seed: the trials use SEED..SEED+TRIALS-1")
    add_cruise_options(p)
    add_out(p, f"{stem}.md (the table) and {stem}.csv (every trial)")
    add_backend(p)


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ompl_social.experiments.tables import TABLE2_R_ROB, TABLE2_SCENARIOS

    p = sub.add_parser("table2", help="sweep r_rob over the Table II scenarios",
                       description="Cruise every scenario at every motion-space radius "
                       "TRIALS times (seeds SEED..SEED+TRIALS-1) and write DIR/table2.md "
                       "(paper layout) and DIR/table2.csv (every trial).")
    p.add_argument("--scenarios", nargs="+", default=list(TABLE2_SCENARIOS),
                   metavar="SCENARIO", help=f"default: {' '.join(TABLE2_SCENARIOS)}")
    p.add_argument("--r-rob", nargs="+", type=r_rob_type(), default=list(TABLE2_R_ROB),
                   metavar="R", help=f"radii in m (default: {' '.join(map(str, TABLE2_R_ROB))})")
    add_table_options(p, "table2")
    p.set_defaults(func=run)


def prepare(args: argparse.Namespace, stem: str, scenarios: Sequence[str]) -> int:
    """Check everything before any cruise runs: the seed range, the outputs (never an
    input), the scenarios (one line, before any worker starts); set ``--backend``. Returns
    the number of worker processes."""
    from ompl_social.outputs import Outputs
    from ompl_social.scene.loader import load_scenario

    if args.seed + args.trials - 1 > SEED_MAX:
        raise OmplSocialError(f"--seed {args.seed} with --trials {args.trials}: the last seed, "
                              f"SEED + TRIALS - 1, must be at most {SEED_MAX}")
    outputs = Outputs()
    out = outputs.folder("--out", args.out)
    for name in (f"{stem}.md", f"{stem}.csv"):
        outputs.file("--out", str(out / name))
    for s in scenarios:
        outputs.add_inputs([s, *load_scenario(s).inputs])
    apply_backend(args)
    return worker_count(args)


def budget(opts: CruiseOptions) -> str:
    """"N iterations per plan" or "S s per plan", for a table's header."""
    if opts.plan_iterations:
        return f"{opts.plan_iterations} iterations per plan"
    return f"{opts.plan_time:g} s per plan"


def finish(args: argparse.Namespace, stem: str,
           sweep: Callable[[Callable[[int, int], None]], Sequence[Trial]],
           markdown: Callable[[Sequence[Trial]], str], header: str) -> int:
    """Run ``sweep(progress)``, write DIR/STEM.md (``header`` above the table) and
    DIR/STEM.csv, print the table."""
    from ompl_social.experiments.tables import trials_csv
    from ompl_social.outputs import write_text

    with progress_bar(stem, "cruise") as update:
        trials = sweep(update)
    md = markdown(trials)
    md_path, csv_path = (os.path.join(args.out, f"{stem}.{ext}") for ext in ("md", "csv"))
    write_text(md_path, header + "\n\n" + md)
    write_text(csv_path, trials_csv(trials))
    print(md)
    print(f"wrote {md_path} and {csv_path}")
    return 0


def run(args: argparse.Namespace) -> int:
    from ompl_social.experiments.tables import table2, table2_markdown
    from ompl_social.planning import resolve_planner_name

    workers = prepare(args, "table2", args.scenarios)
    opts = options_from_args(args, planner=resolve_planner_name(args.planner))
    header = (f"Table II, measured: {args.trials} cruises per cell, planner {opts.planner}, "
              f"{budget(opts)}, seeds {args.seed}..{args.seed + args.trials - 1}. Planning "
              "time is the wall time of all planner calls of one cruise.")
    return finish(args, "table2",
                  lambda update: table2(args.scenarios, args.r_rob, args.trials, opts, workers,
                                        update),
                  table2_markdown, header)
