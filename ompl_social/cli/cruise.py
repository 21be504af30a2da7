"""``ompl-social cruise``: auto-cruise among the groups of a scenario (paper Fig. 6, 8, 9)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from typing import TYPE_CHECKING

from ompl_social.errors import OmplSocialError
from ompl_social.ranges import SEED_MAX, integer, real

if TYPE_CHECKING:
    from ompl_social.cruising import CruiseOptions, CruiseResult
    from ompl_social.model.params import SocialParams
    from ompl_social.scene.scenario import Scenario


#: Upper bounds of the cruise options: a plan budget of an hour, a hundred million
#: iterations, a fast car, perception noise of a map's width, a radius of a large hall.
MAX_PLAN_TIME, MAX_ITERATIONS, MAX_SPEED, MAX_NOISE = 3600.0, 10**8, 20.0, 10.0
MAX_CYCLES, MAX_R_ROB = 10**6, 100.0


def add_cruise_options(p: argparse.ArgumentParser) -> None:
    """Options shared by cruise, table2 and table3."""
    p.add_argument("--planner", default="VMDRRTstar",
                   help="planner name (case-insensitive; e.g. RRT, RRTstar, VMDRRTstar)")
    p.add_argument("--plan-time", type=real(0, MAX_PLAN_TIME, lo_open=True, unit="s"),
                   default=0.1, metavar="S", help="time budget per plan in s (default 0.1)")
    p.add_argument("--iterations", type=integer(1, MAX_ITERATIONS), default=None, metavar="N",
                   help="stop each plan after N iterations instead of shortly after its "
                   "first solution: reproducible on any machine")
    p.add_argument("--speed", type=real(0, MAX_SPEED, lo_open=True, unit="m/s"), default=0.5,
                   help="robot speed in m/s (default 0.5)")
    p.add_argument("--noise", type=real(0, MAX_NOISE, unit="m"), default=0.0, metavar="SIGMA",
                   help="std of Gaussian noise on perceived positions in m (headings: "
                   "SIGMA/2 rad)")
    p.add_argument("--track", "--unicycle", dest="track", action="store_true",
                   help="follow sub-paths with the hardware bridge's pure-pursuit tracker on "
                   "a simulated unicycle base (speed, turn-rate and acceleration limits) "
                   "instead of perfectly")
    p.add_argument("--max-cycles", type=integer(1, MAX_CYCLES), default=150,
                   help="cycle bound (default 150)")
    p.add_argument("--no-wait", action="store_true",
                   help="people never wait for the robot (drop the paper's Assumption 2)")
    p.add_argument("--frame-groups", action="store_true",
                   help="cluster each frame afresh instead of tracking groups over the run")
    p.add_argument("--simplify", action="store_true",
                   help="simplify each VMD plan under the VMD cost (docs/cruise.md)")
    p.add_argument("--no-warm-start", action="store_true",
                   help="never keep the rest of the previous path when it is cheaper")


def options_from_args(args: argparse.Namespace, seed: int | None = None,
                      planner: str | None = None) -> CruiseOptions:
    """The :class:`~ompl_social.cruising.CruiseOptions` of the shared command-line options."""
    from ompl_social.cruising import CruiseOptions, PursuitConfig

    for name in ("plan_time", "speed"):
        v = getattr(args, name)
        if not v > 0:
            raise OmplSocialError(f"--{name.replace('_', '-')} must be > 0, got {v:g}")
    if args.noise < 0:
        raise OmplSocialError(f"--noise must be >= 0, got {args.noise:g}")
    if args.iterations is not None and args.iterations < 1:
        raise OmplSocialError(f"--iterations must be >= 1, got {args.iterations}")
    if args.max_cycles < 1:
        raise OmplSocialError(f"--max-cycles must be >= 1, got {args.max_cycles}")
    seed = args.seed if seed is None else seed
    if seed < 0:
        raise OmplSocialError(f"--seed must be an integer >= 0, got {seed}")
    return CruiseOptions(
        planner=planner or args.planner,
        plan_time=max(args.plan_time, 2.0) if args.iterations else args.plan_time,
        plan_iterations=args.iterations,
        seed=seed,
        speed=args.speed, noise_xy=args.noise, noise_heading=args.noise / 2,
        pursuit=PursuitConfig(max_speed=args.speed) if args.track else None,
        max_cycles=args.max_cycles, wait_for_robot=not args.no_wait,
        track_groups=not args.frame_groups, simplify=args.simplify,
        warm_start=not args.no_warm_start)


def params_for(scenario: Scenario, r_rob: float | None) -> SocialParams:
    """The scenario's parameters, with ``r_rob`` replaced when given."""
    if r_rob is None:
        return scenario.params
    if not r_rob > 0:
        raise OmplSocialError(f"--r-rob must be > 0, got {r_rob:g}")
    return dataclasses.replace(scenario.params, r_rob=float(r_rob))


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("cruise", help="auto-cruise among the groups of a scenario",
                       description="Perceive, order the groups (OR-Tools tour), plan to the "
                       "next OOP, drive to the sub-goal on the r_rob circle, repeat (paper "
                       "Fig. 6). Prints the summary; draws Fig. 8 over Fig. 9. Exit status 0 "
                       "when the cruise succeeds, 1 when it fails, 2 on bad input.")
    p.add_argument("scenario", help="a scenario file or built-in name (e.g. default, fig14)")
    p.add_argument("--seed", type=integer(0, SEED_MAX), default=0,
                   help="seed of planner and noise (default 0)")
    p.add_argument("--r-rob", type=real(0, MAX_R_ROB, lo_open=True, unit="m"), default=None,
                   metavar="R",
                   help="radius of the robot motion space in m (default: the scenario's, 1.9)")
    add_cruise_options(p)
    p.add_argument("--json", metavar="FILE", help="write the full result as JSON ('-': stdout)")
    p.add_argument("--out", metavar="FIG.png", help="write the Fig. 8 + Fig. 9 figure here")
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
    fig_path = outputs.file("--out", args.out, kind="figure")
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
    return 0 if res.success else 1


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
