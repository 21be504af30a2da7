"""Cruise figures: the paper's Fig. 8 (trajectory among groups) over Fig. 9 (distance to the
nearest person, T_ddm events), and an animated GIF of a cruise.

Only the CLI and the notebooks import this module; it reuses :mod:`ompl_social.viz.scene`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ompl_social.viz import scene as plotting
from ompl_social.viz.scene import draw_field_magnitude, draw_map, draw_scene

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ompl_social.cruising.records import CruiseResult
    from ompl_social.scene.scenario import Scenario

__all__ = ["draw_cruise", "draw_nearest", "draw_tddm", "cruise_figure", "cruise_animation"]

_PATH = "k"
_SUBGOAL = "#2ca02c"
_STAR = "#ffd700"


def _moving(result: CruiseResult) -> np.ndarray:
    p = result.people
    if len(p) < 2:
        return np.zeros(p.shape[1], dtype=bool)
    spread = p[:, :, :2].max(axis=0) - p[:, :, :2].min(axis=0)
    moving: np.ndarray = np.hypot(spread[:, 0], spread[:, 1]) > 0.05
    return moving


def _draw_gaze(ax: Axes, scene: Any) -> None:
    """Each final group's gaze space as the cruise used it (dotted circle; that of the
    group's best-ranked OOP, eq 19) and that OOP (small star)."""
    from matplotlib.patches import Circle as CirclePatch

    for cands in scene.oops:
        if not cands:
            continue
        c = cands[0]
        col = plotting.group_colour(c.group)
        ax.add_patch(CirclePatch(tuple(c.gaze_centre), c.gaze_radius, fill=False, ec=col,
                                 ls=":", lw=1.2, zorder=5))
        ax.plot(*c.position, marker="*", ms=9, mfc="white", mec=col, mew=1.0, zorder=9,
                ls="none")


def draw_cruise(ax: Axes, scenario: Scenario, result: CruiseResult, *,
                field: bool = True) -> Axes:
    """Fig. 8: the final scene (field, groups, gaze spaces), the robot's trajectory,
    sub-goals (green circles), visited OOPs (yellow stars), walkers' tracks (dotted)."""
    scene = result.final_scene
    poses = result.people[-1] if len(result.people) else scenario.poses()
    if scene is not None and field:
        draw_field_magnitude(ax, scene.field, scenario.bounds, resolution=0.07).set_alpha(0.45)
    labels = scene.labels if scene is not None else None
    draw_scene(ax, scenario, poses, labels, robot=result.robot[-1])
    if scene is not None:
        _draw_gaze(ax, scene)
    for i in np.flatnonzero(_moving(result)):
        tr = result.people[:, i, :2]
        ax.plot(tr[:, 0], tr[:, 1], ls=":", color="k", lw=1.3, zorder=5)
        ax.plot(*tr[0], marker="o", ms=4, mfc="white", mec="k", zorder=5)
    r = result.robot
    ax.plot(r[:, 0], r[:, 1], color=_PATH, lw=1.8, zorder=10, label="robot path")
    ax.plot(*r[0, :2], marker="s", ms=7, color="#08519c", zorder=11, ls="none",
            label="start")
    sg = np.array([s.position for s in result.subgoals]).reshape(-1, 2)
    if len(sg):
        ax.plot(sg[:, 0], sg[:, 1], ls="none", marker="o", ms=8, mfc="none", mec=_SUBGOAL,
                mew=1.6, zorder=11, label="sub-goals")
    ov = np.array(result.oops_visited).reshape(-1, 2)
    if len(ov):
        ax.plot(ov[:, 0], ov[:, 1], ls="none", marker="*", ms=17, mfc=_STAR, mec="k",
                mew=0.8, zorder=12, label="OOPs reached")
        for n, (x, y) in enumerate(ov, 1):
            ax.text(x + 0.18, y + 0.18, str(n), fontsize=8, fontweight="bold", zorder=13,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none",
                          "alpha": 0.8})
    s = result.summary()
    status = "success" if s["success"] else "FAILED"
    ax.set_title(f"{result.scenario}: r_rob = {result.r_rob:g} m, {status}, path "
                 f"{s['path_length']:.1f} m, {s['arrivals']} OOPs reached, planning "
                 f"{s['planning_time']:.2f} s", fontsize=9)
    from matplotlib.lines import Line2D

    handles, _ = ax.get_legend_handles_labels()
    handles += [Line2D([], [], ls=":", color="k", label="walking person's track"),
                Line2D([], [], ls="none", marker="*", mfc="white", mec="k", ms=9,
                       label="OOP and gaze space (final scene)")]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.06), ncol=3,
              fontsize=7.5, framealpha=0.9)
    return ax


def draw_nearest(ax: Axes, result: CruiseResult) -> Axes:
    """Fig. 9(a): distance from the robot to the nearest person, with D_thres."""
    ax.plot(result.times, result.nearest, color="#d62728", lw=1.4,
            label="robot to nearest person")
    ax.axhline(result.d_thres, color="#1f77b4", lw=1.2, ls="--",
               label=f"D_thres = {result.d_thres:g} m")
    for a in result.arrivals:
        if a.visited:
            ax.axvline(a.time, color="0.75", lw=0.8, zorder=0)
    ax.set_xlim(result.times[0], max(result.times[-1], result.times[0] + 1e-6))
    ax.set_ylim(0, max(float(np.nanmax(result.nearest)) * 1.1, 2 * result.d_thres))
    ax.set_ylabel("distance (m)")
    ax.set_title(f"(a) distance to the nearest person (min {result.min_distance:.2f} m; "
                 "grey: OOP reached)", fontsize=9)
    ax.legend(loc="upper right", fontsize=7)
    ax.grid(alpha=0.3)
    return ax


def draw_tddm(ax: Axes, result: CruiseResult) -> Axes:
    """Fig. 9(b): dynamic determination moments, T_ddm = 1 when the target changed."""
    t, v = result.tddm
    if len(t):
        m, s, b = ax.stem(t, v, basefmt=" ")
        m.set_markersize(4)
        s.set_linewidth(1.0)
    ax.set_ylim(-0.1, 1.3)
    ax.set_yticks([0, 1])
    ax.set_xlim(result.times[0], max(result.times[-1], result.times[0] + 1e-6))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("T_ddm")
    ax.set_title("(b) dynamic determination at each sub-goal (1 = target group changed)",
                 fontsize=9)
    ax.grid(alpha=0.3)
    return ax


def cruise_figure(scenario: Scenario, result: CruiseResult,
                  title: str | None = None) -> Figure:
    """Fig. 8 (trajectory) above Fig. 9 (a) nearest distance and (b) T_ddm."""
    plt = plotting._mpl()
    # the map panel follows the map's aspect (a square room: 4.6 of 6.8 units; a corridor
    # 16 m x 6 m: less, the time plots keep their height)
    w, h = scenario.size
    top = 1.0 + 3.6 * min(1.0, h / w) if w > 0 else 4.6
    fig: Figure = plt.figure(figsize=(8.0, 12.8 / 6.8 * (top + 2.2)), constrained_layout=True)
    gs = fig.add_gridspec(3, 1, height_ratios=[top, 1.25, 0.95])
    draw_cruise(fig.add_subplot(gs[0]), scenario, result)
    draw_nearest(fig.add_subplot(gs[1]), result)
    draw_tddm(fig.add_subplot(gs[2]), result)
    if title:
        fig.suptitle(title)
    return fig


def cruise_animation(scenario: Scenario, result: CruiseResult, path: str, *,
                     fps: int = 8, frame_dt: float = 1.0, dpi: int = 72) -> int:
    """Write an animated GIF of the cruise (one frame per ``frame_dt`` s of scene time).

    The map is drawn once; the people, the robot, its trail, the sub-goals and the OOPs
    reached are artists created once and updated in place at every frame.
    Returns the number of frames. Uses matplotlib's PillowWriter.
    """
    import os

    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.patches import Circle as CirclePatch

    plt = plotting._mpl()
    times = result.times
    idx = np.unique(np.searchsorted(times, np.arange(times[0], times[-1] + frame_dt,
                                                     frame_dt)).clip(0, len(times) - 1))
    fig, ax = plt.subplots(figsize=(6, 6), constrained_layout=True)
    draw_map(ax, scenario)
    n_people = result.people.shape[1]
    people = ax.scatter([], [], s=60, c="white", edgecolors="#d62728", zorder=6)
    heads = ax.quiver(np.zeros(n_people), np.zeros(n_people), np.zeros(n_people),
                      np.zeros(n_people), color="#d62728", scale=1, scale_units="xy",
                      angles="xy", width=0.005, zorder=7)
    trail, = ax.plot([], [], color="k", lw=1.6, zorder=9)
    robot = CirclePatch((0, 0), scenario.robot.radius, fc=plotting.ROBOT_FACE,
                        ec=plotting.ROBOT_EDGE, zorder=10)
    ax.add_patch(robot)
    sg = ax.scatter([], [], s=70, facecolors="none", edgecolors=_SUBGOAL, zorder=11)
    stars = ax.scatter([], [], s=200, marker="*", c=_STAR, edgecolors="k", zorder=12)
    title = ax.set_title("")

    def update(n: int) -> list[Any]:
        i = idx[n]
        t = times[i]
        p = result.people[i]
        people.set_offsets(p[:, :2])
        heads.set_offsets(p[:, :2])
        heads.set_UVC(0.45 * np.cos(p[:, 2]), 0.45 * np.sin(p[:, 2]))
        trail.set_data(result.robot[: i + 1, 0], result.robot[: i + 1, 1])
        robot.center = tuple(result.robot[i, :2])
        done_sg = [s.position for s in result.subgoals if s.time <= t]
        sg.set_offsets(np.array(done_sg).reshape(-1, 2))
        done = [a.oop for a in result.arrivals if a.visited and a.time <= t]
        stars.set_offsets(np.array(done).reshape(-1, 2))
        title.set_text(f"{result.scenario}  t = {t:5.1f} s  OOPs reached: {len(done)}")
        return [people, heads, trail, robot, sg, stars, title]

    anim = FuncAnimation(fig, update, frames=len(idx), blit=False)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    anim.save(path, writer=PillowWriter(fps=fps), dpi=dpi)
    plt.close(fig)
    return len(idx)
