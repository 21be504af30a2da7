"""The figure of one planning query (``ompl-social plan --png``).

The field magnitude and direction of the scene (paper Fig. 7), the groups with their best
OOP and gaze space, each person's personal radius, the planner's tree when it was kept,
and the path with its waypoints.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ompl_social.viz import scene as plotting

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ompl_social.planning import PlanResult
    from ompl_social.scene.analysis import SceneAnalysis

__all__ = ["plan_figure", "draw_plan"]

_TREE_EDGE = "#2ca02c"
_TREE_VERTEX = "#1b7a1b"
_PATH = "#111111"
_WAYPOINT = "#ffd700"


def draw_plan(ax: Axes, result: PlanResult) -> Axes:
    """The tree (green, when ``result.tree`` is set), the goal, the path and its waypoints."""
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle as CirclePatch

    if result.tree is not None and len(result.tree[1]):
        vertices, edges = result.tree
        ax.add_collection(LineCollection(list(edges), colors=_TREE_EDGE, linewidths=0.35,
                                         alpha=0.45, zorder=4))
        ax.plot(vertices[:, 0], vertices[:, 1], ".", ms=1.2, color=_TREE_VERTEX, alpha=0.6,
                zorder=4)
    ax.add_patch(CirclePatch(tuple(result.goal), 0.1, fc="none", ec="k", lw=1.0, zorder=11))
    plotting.draw_path(ax, result.path, colour=_PATH, lw=2.4, label=result.planner)
    ax.plot(*result.path.T, "o", ms=2.5, color=_WAYPOINT, mec="k", mew=0.4, zorder=11)
    return ax


def plan_figure(analysis: SceneAnalysis, result: PlanResult) -> Figure:
    """One panel: the scene of ``analysis`` under the field, and the query's ``result``.

    Parameters
    ----------
    analysis : SceneAnalysis
        The scene the query was planned in (its field, groups and OOPs are drawn).
    result : PlanResult
        The query's outcome; its tree is drawn when it was requested.
    """
    from matplotlib.patches import Circle as CirclePatch

    sc = analysis.scenario
    plt = plotting._mpl()
    fig: Figure
    # the figure follows the map's aspect (a square room: 8.2 x 7.6; a 16 m x 6 m corridor
    # no longer floats in white space)
    w, h = sc.size
    fig, ax = plt.subplots(figsize=(8.2, 1.6 + 6.0 * min(1.0, h / w) if w > 0 else 7.6),
                           constrained_layout=True)
    im = plotting.draw_field_magnitude(ax, analysis.field, sc.bounds, resolution=0.07)
    im.set_alpha(0.55)
    plotting.draw_field_direction(ax, analysis.field, sc.bounds, step=0.7)
    plotting.draw_scene(ax, sc, analysis.poses, analysis.labels)
    plotting.draw_oops(ax, analysis.oops, all_candidates=False)
    for x, y in analysis.poses[:, :2]:
        ax.add_patch(CirclePatch((x, y), analysis.params.personal_radius, fill=False, ec="0.4",
                                 lw=0.6, ls="-", zorder=5))
    draw_plan(ax, result)
    goal = f"G{result.goal_group + 1}" if result.goal_group is not None else "point"
    ax.set_title(f"{result.planner} on {sc.name} to {goal}: VMD cost {result.cost:.1f}, "
                 f"length {result.length:.2f} m,\n{result.vertices} vertices, "
                 f"min person distance {result.min_person_distance:.2f} m", fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    fig.colorbar(im, ax=ax, shrink=0.7, label="|V_gC| (log scale)")
    return fig
