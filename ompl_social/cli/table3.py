"""``ompl-social table3``: the paper's Table III (planner inside the cruise), measured here."""

from __future__ import annotations

import argparse

from ompl_social.cli.cruise import options_from_args, r_rob_type
from ompl_social.cli.table2 import add_table_options, budget, finish, prepare


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from ompl_social.experiments.tables import TABLE3_PLANNERS

    p = sub.add_parser("table3", help="compare planners inside the cruise",
                       description="Cruise SCENARIO TRIALS times with each planner and write "
                       "DIR/table3.md (time, path length, nodes: mean ± std) and "
                       "DIR/table3.csv.")
    p.add_argument("--scenario", default="fig14", help="scenario (default fig14)")
    p.add_argument("--planners", nargs="+", default=list(TABLE3_PLANNERS), metavar="NAME",
                   help=f"default: {' '.join(TABLE3_PLANNERS)}")
    p.add_argument("--r-rob", type=r_rob_type(), default=1.9, metavar="R",
                   help="radius of the robot motion space in m (default 1.9)")
    add_table_options(p, "table3")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_social.experiments.tables import table3, table3_markdown
    from ompl_social.planning import resolve_planner_name

    workers = prepare(args, "table3", [args.scenario])
    planners = [resolve_planner_name(p) for p in args.planners]
    opts = options_from_args(args, planner=planners[0])
    header = (f"Table III, measured: cruise on {args.scenario} at r_rob = {args.r_rob:g} m, "
              f"{args.trials} seeds per planner ({args.seed}..{args.seed + args.trials - 1}), "
              f"{budget(opts)}. Time = wall time of all planner calls of one cruise; Node = "
              "planner vertices summed over it.")
    return finish(args, "table3",
                  lambda update: table3(args.scenario, planners, args.trials, args.r_rob, opts,
                                        workers, update),
                  table3_markdown, header)
