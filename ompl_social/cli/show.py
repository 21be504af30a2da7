"""``ompl-social show``: groups, OOPs and the field of a scenario, as a table and a figure."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

import numpy as np

from ompl_social.cli.common import add_at, add_png

if TYPE_CHECKING:
    from ompl_social.scene.analysis import SceneAnalysis


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("show", help="print a scenario's groups and OOPs and draw its field",
                       description="Cluster the people of SCENARIO, build the proxemics field, "
                       "find each group's observation positions and draw them (paper Fig. 7).")
    p.add_argument("scenario", help="a scenario file or built-in name (e.g. default)")
    add_at(p)
    add_png(p, "the field, the groups, their OOPs and gaze spaces")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ompl_social.outputs import Outputs, save_figure
    from ompl_social.scene.analysis import analyse_scene
    from ompl_social.scene.loader import load_scenario

    outputs = Outputs([args.scenario])
    fig_path = outputs.file("--png", args.png, kind="figure")
    sc = load_scenario(args.scenario)
    outputs.add_inputs(sc.inputs)
    scene = analyse_scene(sc, t=args.at)
    print(format_scene(scene))
    if fig_path:
        from ompl_social.viz import scene as plotting

        fig = plotting.scene_figure(sc, scene.poses, scene.labels, scene.field, scene.oops,
                                    title=f"{sc.name} at t = {args.at:g} s")
        save_figure(fig, fig_path)
        print(f"wrote {fig_path}")
    return 0


def format_scene(scene: SceneAnalysis) -> str:
    """One line per group: kind, members, best OOP, gaze radius, residual, candidates."""
    sc = scene.scenario
    lines = [f"scenario {sc.name}: {len(sc.people)} people, {scene.n_groups} groups, "
             f"{len(sc.obstacles)} obstacles, map {sc.size[0]:g} m x {sc.size[1]:g} m"]
    lines.append(f"{'group':<6}{'kind':<20}{'members':<22}{'OOP x':>7}{'OOP y':>7}"
                 f"{'heading':>9}{'gaze R':>8}{'residual':>10}{'cands':>6}")
    for k in range(scene.n_groups):
        members = ",".join(sc.people[i].id for i in np.flatnonzero(scene.labels == k))
        kind = scene.kinds[k].value
        cands = scene.oops[k]
        if cands:
            c = cands[0]
            lines.append(f"G{k + 1:<5}{kind:<20}{members:<22}{c.position[0]:7.2f}"
                         f"{c.position[1]:7.2f}{np.degrees(c.heading):8.1f}d{c.gaze_radius:8.2f}"
                         f"{c.residual:10.1e}{len(cands):6d}")
        else:
            lines.append(f"G{k + 1:<5}{kind:<20}{members:<22}{'(no admissible OOP)':>41}")
    return "\n".join(lines)
