"""``ompl-social table3``: the paper's Table III (planner inside the cruise), measured here."""

from __future__ import annotations

import argparse
import os

from ompl_social.cli.cruise import add_cruise_options, options_from_args
from ompl_social.cli.plan import add_backend_option, apply_backend
from ompl_social.cli.table2 import (
    add_table_options,
    check_common,
    progress_bar,
    r_rob_type,
    write_outputs,
)


def register(sub: argparse._SubParsersAction) -> None:
    from ompl_social.experiments.tables import TABLE3_PLANNERS

    p = sub.add_parser("table3", help="compare planners inside the cruise",
                       description="Cruise SCENARIO TRIALS times with each planner and write "
                       "DIR/table3.md (time, path length, nodes: mean ± std) and "
                       "DIR/table3.csv.")
    p.add_argument("--scenario", default="fig14", help="scenario (default fig14)")
    p.add_argument("--planners", nargs="+", default=list(TABLE3_PLANNERS), metavar="NAME",
                   help=f"default: {' '.join(TABLE3_PLANNERS)}")
    add_table_options(p)
    p.add_argument("--r-rob", type=r_rob_type(), default=1.9, metavar="R",
                   help="radius of the robot motion space in m (default 1.9)")
    add_cruise_options(p)
    p.add_argument("--out", metavar="DIR", required=True, help="output folder")
    add_backend_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_social.experiments.tables import table3, table3_markdown, trials_csv
    from ompl_social.planning import resolve_planner_name
    from ompl_social.scene.loader import load_scenario

    workers = check_common(args)
    apply_backend(args)
    load_scenario(args.scenario)
    planners = [resolve_planner_name(p) for p in args.planners]
    opts = options_from_args(args, planner=planners[0])
    update, close = progress_bar(args.trials * len(planners), "table3")
    try:
        trials = table3(args.scenario, planners, args.trials, args.r_rob, opts, workers,
                        update)
    finally:
        close()
    md = table3_markdown(trials)
    header = (f"Table III, measured: cruise on {args.scenario} at r_rob = {args.r_rob:g} m, "
              f"{args.trials} seeds per planner ({args.seed}..{args.seed + args.trials - 1}), "
              f"{opts.plan_iterations or opts.plan_time} "
              f"{'iterations' if opts.plan_iterations else 's'} per plan. Time = wall time "
              "of all planner calls of one cruise; Node = planner vertices summed over it.")
    write_outputs(args.out, "table3", md, trials_csv(trials), header)
    print(md)
    print(f"wrote {os.path.join(args.out, 'table3.md')} and table3.csv")
    return 0
