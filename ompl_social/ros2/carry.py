"""Driving on through an intermediate sub-goal while the next sub-path is planned.

The cruise policy (paper Fig. 6, Section II.C.3) cuts each planned path where it leaves the
motion-space circle ``r_rob`` and plans again once the robot is within ``reach_tolerance``
of that sub-goal. Tracked as it is, every sub-path ends in pure pursuit's slow-down over
its last metre (:func:`~ompl_social.cruising.pursuit.pure_pursuit`), so a robot that only
passes through a sub-goal stops at each one. :func:`carried_path` gives the tracker the
sub-path extended straight on by a short stretch past such a sub-goal, only when that
stretch is free in the perception the policy planned in (obstacles, personal discs and
non-target gaze spaces grown by the robot radius, as the planner's own free space,
:func:`~ompl_social.planning.planning_scene.free_space`). The next sub-path, planned while the robot
drives on, replaces it; if none comes the robot stops at the end of the free stretch.
A sub-path that ends at an OOP (the robot must stop there and turn to eq 15's heading) is
never extended. Needs no rclpy.
"""

from __future__ import annotations

import numpy as np

from ompl_social.arrays import FloatArray
from ompl_social.cruising.policy import Command, CommandKind, group_key
from ompl_social.planning.planning_scene import free_space
from ompl_social.scene.analysis import SceneAnalysis

__all__ = ["carried_path"]


def carried_path(cmd: Command, scene: SceneAnalysis, length: float) -> FloatArray | None:
    """``cmd.path`` with one more point ``length`` m straight on past its end, or None.

    None when ``cmd`` is not a FOLLOW to an intermediate sub-goal (``cmd.heading`` is set
    at an OOP), ``length`` is 0, the path's last segment has no direction, or the straight
    stretch leaves the free space of ``scene`` for a query towards ``cmd.target``.

    Examples
    --------
    >>> import ompl_social as osoc
    >>> sc = osoc.load_scenario("default")
    >>> scene = osoc.analyse_scene(sc, 0.0)
    >>> cmd = Command(CommandKind.FOLLOW, 0.0, path=np.array([[1.0, 1.0], [2.0, 1.0]]),
    ...               target=("p8",))
    >>> carried_path(cmd, scene, 0.5)[-1].tolist()
    [2.5, 1.0]
    """
    if cmd.kind is not CommandKind.FOLLOW or cmd.path is None or cmd.heading is not None \
            or not length > 0 or len(cmd.path) < 2:
        return None
    path = np.asarray(cmd.path, dtype=float)
    step = path[-1] - path[-2]
    norm = float(np.hypot(*step))
    if not norm > 1e-9:
        return None
    end = path[-1] + step / norm * length
    labels = [k for k in range(scene.n_groups) if group_key(scene, k) == cmd.target]
    target = labels[0] if labels else None
    sc = scene.scenario
    n = len(scene.poses)
    ids = tuple(sc.ids) if len(sc.ids) == n else tuple(f"person {i}" for i in range(n))
    gaze = tuple((float(g.centre[0]), float(g.centre[1]), float(g.radius), int(g.group))
                 for g in scene.gaze_spaces)
    x0, y0, x1, y1 = (float(v) for v in sc.bounds)
    # one clearance cell over the whole map: the segment check is then the exact one, and
    # building the free space costs well under a millisecond
    free = free_space((x0, y0, x1, y1), float(sc.robot.radius), tuple(sc.obstacles),
                      np.asarray(scene.poses[:, :2], dtype=float), ids, gaze, scene.params,
                      target, clear_res=max(x1 - x0, y1 - y0))
    if not free.segment_valid(float(path[-1, 0]), float(path[-1, 1]), float(end[0]),
                              float(end[1])):
        return None
    return np.vstack([path, end])
