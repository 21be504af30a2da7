"""``ompl-social cruise``: auto-cruise among the groups of a scenario (paper Fig. 6, 8, 9)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING

from ompl_social.cli.common import (
    add_iterations,
    add_json,
    add_max_speed,
    add_png,
    add_seed,
    add_time,
)
from ompl_social.errors import ExitStatus
from ompl_social.ranges import integer, real

if TYPE_CHECKING:
    from ompl_social.cruising import CruiseOptions, CruiseResult
    from ompl_social.model.params import SocialParams
    from ompl_social.scene.scenario import Scenario


#: Upper bounds of the cruise options: perception noise of a map's width, a million
#: cycles, a motion-space radius of a large hall.
MAX_NOISE, MAX_CYCLES, MAX_R_ROB = 10.0, 10**6, 100.0


def add_cruise_options(p: argparse.ArgumentParser) -> None:
    """Options shared by cruise, table2 and table3."""
    p.add_argument("--planner", default="VMDRRTstar", metavar="NAME",
                   help="planner name (case-insensitive; e.g. RRT, RRTstar, VMDRRTstar)")
    add_time(p, 0.1)
    add_iterations(p, None, "stop each plan after N iterations instead of shortly after its "
                   "first solution: the same cruise whatever the load")
    add_max_speed(p, 0.5, ": the speed it drives at, the pursuit's limit with --track")
    p.add_argument("--noise", type=real(0, MAX_NOISE, unit="m"), default=0.0, metavar="SIGMA",
                   help="std of Gaussian noise on perceived positions in m (headings: "
                   "SIGMA/2 rad)")
    p.add_argument("--track", action="store_true",
                   help="follow sub-paths with the hardware bridge's pure-pursuit tracker on "
                   "a simulated unicycle base (speed, turn-rate and acceleration limits) "
                   "instead of perfectly")
    p.add_argument("--max-cycles", type=integer(1, MAX_CYCLES), default=150, metavar="N",
                   help="cycle bound (default 150)")
    p.add_argument("--no-wait", action="store_true",
                   help="people never wait for the robot (drop the paper's Assumption 2)")
    p.add_argument("--frame-groups", action="store_true",
                   help="cluster each frame afresh instead of tracking groups over the run")
    p.add_argument("--simplify", action="store_true",
                   help="simplify each VMD plan under the VMD cost (docs/cruise.md)")
    p.add_argument("--no-warm-start", action="store_true",
                   help="never keep the rest of the previous path when it is cheaper")


def options_from_args(args: argparse.Namespace, planner: str | None = None) -> CruiseOptions:
    """The :class:`~ompl_social.cruising.CruiseOptions` of the shared command-line options
    (their ranges are checked while parsing)."""
    from ompl_social.cruising import CruiseOptions, PursuitConfig

    return CruiseOptions(
        planner=planner or args.planner,
        plan_time=max(args.time, 2.0) if args.iterations else args.time,
        plan_iterations=args.iterations,
        seed=args.seed,
        speed=args.max_speed, noise_xy=args.noise, noise_heading=args.noise / 2,
        pursuit=PursuitConfig(max_speed=args.max_speed) if args.track else None,
        max_cycles=args.max_cycles, wait_for_robot=not args.no_wait,
        track_groups=not args.frame_groups, simplify=args.simplify,
        warm_start=not args.no_warm_start)


def params_for(scenario: Scenario, r_rob: float | None) -> SocialParams:
    """The scenario's parameters, with ``r_rob`` replaced when given."""
    if r_rob is None:
        return scenario.params
    return dataclasses.replace(scenario.params, r_rob=float(r_rob))


def r_rob_type() -> Callable[[str], float]:
    """The ``type=`` of ``--r-rob``: a radius in (0, MAX_R_ROB] m."""
    return real(0, MAX_R_ROB, lo_open=True, unit="m")


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("cruise", help="auto-cruise among the groups of a scenario",
                       description="Perceive, order the groups (OR-Tools tour), plan to the "
                       "next OOP, drive to the sub-goal on the r_rob circle, repeat (paper "
                       "Fig. 6). Prints the summary; draws Fig. 8 over Fig. 9. Exit status 0 "
                       "when the cruise succeeds, 1 when it fails (its outputs are written "
                       "either way), 2 on bad input.")
    p.add_argument("scenario", help="a scenario file or built-in name (e.g. default, fig14)")
    add_seed(p, "seed of planner and noise")
    p.add_argument("--r-rob", type=r_rob_type(), default=None, metavar="R",
                   help="radius of the robot motion space in m (default: the scenario's, 1.9)")
    add_cruise_options(p)
    add_json(p, "the full result")
    add_png(p, "Fig. 8 over Fig. 9")
    p.add_argument("--gif", metavar="ANIM.gif", help="write an animation here")
    p.add_argument("--mcap", metavar="RUN.mcap",
                   help="record the run as ROS 2 messages in an MCAP file (Foxglove, ros2 bag; "
                   "needs the ros2 extra)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_social.cruising import cruise
    from ompl_social.outputs import Outputs, save_figure, write_text
    from ompl_social.planning import resolve_planner_name
    from ompl_social.scene.loader import load_scenario

    outputs = Outputs([args.scenario])
    json_path = outputs.file("--json", args.json, stdout_ok=True)
    fig_path = outputs.file("--png", args.png, kind="figure")
    gif_path = outputs.file("--gif", args.gif, kind="gif")
    mcap_path = outputs.file("--mcap", args.mcap)
    sc = load_scenario(args.scenario)
    outputs.add_inputs(sc.inputs)
    params = params_for(sc, args.r_rob)
    opts = options_from_args(args, planner=resolve_planner_name(args.planner))
    res = cruise(sc, params, opts)
    # with --json - stdout carries only the JSON; the summary and notes go to stderr
    say = sys.stderr if json_path == "-" else sys.stdout
    print(format_summary(res), file=say)
    if json_path:
        write_text(json_path, res.to_json(indent=1))
        if json_path != "-":
            print(f"wrote {json_path}", file=say)
    if fig_path:
        from ompl_social.viz.cruise import cruise_figure

        save_figure(cruise_figure(sc, res), fig_path)
        print(f"wrote {fig_path}", file=say)
    if gif_path:
        from ompl_social.outputs import replacing
        from ompl_social.viz.cruise import cruise_animation

        with replacing(gif_path, suffix=".part.gif") as tmp:
            n = cruise_animation(sc, res, str(tmp), frame_dt=max(1.0, res.duration / 40))
        print(f"wrote {gif_path} ({n} frames)", file=say)
    if mcap_path:
        from ompl_social.outputs import replacing
        from ompl_social.ros2.mcap import record_cruise

        with replacing(mcap_path, suffix=".part.mcap") as tmp:
            counts = record_cruise(res, str(tmp))
        print(f"wrote {mcap_path} ({sum(counts.values())} messages)", file=say)
    # outputs are written either way; the status tells scripts whether the cruise succeeded
    return ExitStatus.DONE if res.success else ExitStatus.FAILED


def format_summary(res: CruiseResult) -> str:
    """The few lines ``cruise`` prints about one cruise."""
    s = res.summary()
    lines = [
        f"cruise {s['scenario']}: {'SUCCESS' if s['success'] else 'FAILED'} "
        f"({s['end_reason']}, {s['cycles']} cycles, {s['duration']:.1f} s scene time)",
        f"  r_rob {s['r_rob']:g} m, planner {res.options.planner}, seed {res.options.seed}",
        f"  OOPs reached {s['arrivals']}, groups seen {len(res.groups_seen)}, "
        f"final groups {len(res.final_groups)}"
        + (f" (without admissible OOP: {', '.join(s['unobservable'])})"
           if s["unobservable"] else ""),
        f"  path length {s['path_length']:.2f} m, planning time {s['planning_time']:.2f} s "
        f"over {s['plans']} plans, vertices {s['vertices']}",
        f"  nearest person {s['min_distance']:.2f} m (D_thres {s['d_thres']:g} m), "
        f"gaze-space entries {s['gaze_entries']}, target changes {s['tddm_changes']}",
    ]
    order = " -> ".join("+".join(a.group) for a in res.arrivals if a.visited)
    lines.append(f"  visits: {order or '(none)'}")
    for f in res.failures:
        lines.append(f"  note t={f.time:.1f}s {f.kind} {'+'.join(f.group)}: {f.message}")
    return "\n".join(lines)
