"""``ompl-social demo``: the scene of ``default`` and a cruise among its groups."""

from __future__ import annotations

import argparse

from ompl_social.cli.common import add_out, add_seed
from ompl_social.errors import ExitStatus

#: The files demo writes into ``--out``.
FILES = ("scene.png", "cruise.png", "cruise.json")


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("demo", help="show the default scene and cruise among its groups",
                       description="Print the groups and OOPs of the built-in scenario "
                       "'default', cruise among them, and write DIR/scene.png, "
                       "DIR/cruise.png and DIR/cruise.json. Exit status 1 when the cruise "
                       "fails (the files are written either way).")
    add_out(p, ", ".join(FILES), default="out")
    add_seed(p, "planner seed")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_social.cli.cruise import format_summary
    from ompl_social.cli.show import format_scene
    from ompl_social.cruising import CruiseOptions, cruise
    from ompl_social.outputs import Outputs, save_figure, write_text
    from ompl_social.scene.analysis import analyse_scene
    from ompl_social.scene.loader import load_scenario
    from ompl_social.viz import scene as plotting
    from ompl_social.viz.cruise import cruise_figure

    outputs = Outputs()
    out = outputs.folder("--out", args.out)
    for name in FILES:
        outputs.file("--out", str(out / name))
    sc = load_scenario("default")
    scene = analyse_scene(sc)
    print(format_scene(scene))
    print()
    res = cruise(sc, options=CruiseOptions(seed=args.seed))
    print(format_summary(res))
    print()
    save_figure(plotting.scene_figure(sc, scene.poses, scene.labels, scene.field, scene.oops,
                                      title=f"{sc.name} at t = 0 s"), str(out / "scene.png"))
    save_figure(cruise_figure(sc, res), str(out / "cruise.png"))
    write_text(str(out / "cruise.json"), res.to_json(indent=1))
    for name in FILES:
        print(f"wrote {out / name}")
    return ExitStatus.DONE if res.success else ExitStatus.FAILED
