"""An independent check of a planned path: plain geometry, none of the planner's code.

:func:`path_violations` re-derives the free space of paper Section II.C.2 from a scene
analysis (each person's personal disc and every gaze space grown by the robot radius, the
target's own gaze space open by 1 mm, the obstacles' reactive boundaries, the map) and
tests a polyline against it with :mod:`ompl_social.model.geometry` only, so a benchmark or
a test that uses it does not grade the validity checker with itself.

Examples
--------
>>> from ompl_social.scene.analysis import analyse_scene
>>> from ompl_social.scene.loader import load_scenario
>>> an = analyse_scene(load_scenario("default"))
>>> a = an.scenario.robot_pose[:2]
>>> path_violations(an, 0, np.array([a, a + [0.5, 0.0]]))
[]
>>> [what for what, _, _ in path_violations(an, 0, np.array([a, an.poses[0, :2]]))][:1]
['person']
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ompl_social.arrays import FloatArray
from ompl_social.model.geometry import obstacle_clearance, segment_point_distance

if TYPE_CHECKING:
    from ompl_social.scene.analysis import SceneAnalysis

__all__ = ["path_violations"]


def path_violations(an: SceneAnalysis, target: int, path: FloatArray,
                    step: float = 0.005) -> list[tuple[str, FloatArray, FloatArray]]:
    """Every reason the polyline ``path`` (k, 2) towards group ``target`` is invalid, as
    (what, segment start, segment end): ``"person"``, ``"gaze G<k>"``, ``"obstacle"`` or
    ``"bounds"``; empty when the path is valid. Obstacles and bounds are sampled every
    ``step`` metres along each segment; discs are tested exactly."""
    sc = an.scenario
    rr, pr = sc.robot.radius, an.params.personal_radius
    discs = [(q, pr + rr, "person") for q in an.poses[:, :2]]
    discs += [(g.centre, g.radius - 1e-3 if g.group == target else g.radius + rr,
               f"gaze G{g.group + 1}") for g in an.gaze_spaces]
    bad: list[tuple[str, FloatArray, FloatArray]] = []
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    for a, b in zip(p[:-1], p[1:], strict=True):
        bad += [(what, a, b) for c, r, what in discs
                if float(segment_point_distance(a, b, c)) < r - 1e-6]
        n = max(2, int(np.ceil(np.linalg.norm(b - a) / step)) + 1)
        pts = a + np.linspace(0, 1, n)[:, None] * (b - a)
        if sc.obstacles and obstacle_clearance(pts, sc.obstacles).min() < rr - 1e-3:
            bad.append(("obstacle", a, b))
        if not sc.in_bounds(pts, pad=rr - 1e-6).all():
            bad.append(("bounds", a, b))
    return bad
