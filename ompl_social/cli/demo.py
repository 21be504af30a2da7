"""``ompl-social demo``: the scene of ``default`` and a cruise among its groups."""

from __future__ import annotations

import argparse
import os

from ompl_social.errors import OmplSocialError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="show the default scene and cruise among its groups",
                       description="Print the groups and OOPs of the built-in scenario "
                       "'default', cruise among them, and write DIR/scene.png, "
                       "DIR/cruise.png and DIR/cruise.json.")
    p.add_argument("--out", metavar="DIR", default="out", help="output folder (default out)")
    p.add_argument("--seed", type=int, default=0, help="planner seed (default 0)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_social.cli.cruise import format_summary
    from ompl_social.cli.show import format_scene
    from ompl_social.cruising import CruiseOptions, cruise
    from ompl_social.scene.analysis import analyse_scene
    from ompl_social.scene.scenario import load_scenario
    from ompl_social.viz import scene as plotting
    from ompl_social.viz.cruise import cruise_figure

    out = args.out
    if os.path.exists(out) and not os.path.isdir(out):
        raise OmplSocialError(f"--out {out} exists and is not a directory")
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as exc:
        raise OmplSocialError(f"cannot create {out}: {exc.strerror}") from None
    sc = load_scenario("default")
    scene = analyse_scene(sc)
    print(format_scene(scene))
    print()
    res = cruise(sc, options=CruiseOptions(seed=args.seed))
    print(format_summary(res))
    print()
    try:
        plotting.save(plotting.scene_figure(sc, scene.poses, scene.labels, scene.field,
                                            scene.oops, title=f"{sc.name} at t = 0 s"),
                      os.path.join(out, "scene.png"))
        plotting.save(cruise_figure(sc, res), os.path.join(out, "cruise.png"))
        with open(os.path.join(out, "cruise.json"), "w", encoding="utf-8") as f:
            f.write(res.to_json(indent=1) + "\n")
    except OSError as exc:
        raise OmplSocialError(f"cannot write to {out}: {exc.strerror}") from None
    for name in ("scene.png", "cruise.png", "cruise.json"):
        print(f"wrote {os.path.join(out, name)}")
    return 0
