"""The simulated world of an offline cruise: people on their timed motion, and what is
measured along the robot's motion (nearest person, gaze-space entries).

Choices the paper leaves open (docs/cruise.md, "Model notes"):

* The paper's Assumption 2 ("the individual will notice the robot and wait for robot's
  arrival") is an option, on by default: members of the target group within
  ``wait_distance`` of the robot pause their timed motion until the group is visited.
  Having noticed the robot, a walker who waited for it goes on once the robot is out of
  their way: farther than ``wait_distance``, or not ahead of them within D_thres plus the
  robot radius of their line of travel. A walker's OOP lies ahead of them, on their path:
  released as soon as the visit ends, a scripted walker would walk into the robot
  standing there (fig14, seed 2, with tracked groups: 0.30 m; seeds 8 and 15 without:
  0.54 m and 0.62 m). Someone who only turns in place goes on at once. A waiting person
  keeps the velocity of their schedule: paused in mid-walk, they are perceived as the
  walker they are, not as a standing person (with velocity 0, on fig14 seed 2 at 1500
  iterations q3, paused near G2, formed a trio with it there, then walked on into place
  once released and carried the trio's gaze space onto the robot).
* Distance to the nearest person is measured from the robot's disc (centre distance minus
  the robot radius) to the person's centre, and compared with D_thres.
* Gaze-space entry is the robot's centre inside a group's gaze disc by more than
  ``gaze_tolerance``; the disc moves with its members while the robot travels.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ompl_social.arrays import FloatArray
from ompl_social.cruising.options import CruiseOptions
from ompl_social.cruising.records import GroupKey
from ompl_social.model.group_tracking import TrackingParams
from ompl_social.model.observation import gaze_centre
from ompl_social.model.params import SocialParams
from ompl_social.scene.scenario import Scenario

__all__ = ["SimWorld", "Recorder", "GazeWatch"]

#: A gaze space to watch: (group, member indices, radius); its centre follows the members.
GazeWatch = tuple[GroupKey, NDArray[np.int64], float]


class SimWorld:
    """Ground truth: people on their timed motion, each with its own clock (for waiting).

    Parameters
    ----------
    scenario : Scenario
    options : CruiseOptions
        ``wait_for_robot``, ``wait_distance`` and the perception noise.
    rng : numpy.random.Generator
        Source of the perception noise.
    """

    def __init__(self, scenario: Scenario, options: CruiseOptions,
                 rng: np.random.Generator) -> None:
        self.scenario = scenario
        self.options = options
        self.rng = rng
        self.n = len(scenario.people)
        self.clocks = np.zeros(self.n)
        self.ends = np.array([p.waypoints[-1].t if p.waypoints else 0.0
                              for p in scenario.people])
        self._index = {pid: i for i, pid in enumerate(scenario.ids)}
        #: who paused for the robot at the last :meth:`advance` (they stand still)
        self.paused = np.zeros(self.n, dtype=bool)

    def _scheduled(self) -> tuple[FloatArray, FloatArray]:
        """Poses (n, 3) and velocities (n, 2) of everyone's schedule at their own clock."""
        poses = np.zeros((self.n, 3))
        vels = np.zeros((self.n, 2))
        for c in np.unique(self.clocks):
            sel = self.clocks == c
            poses[sel] = self.scenario.poses(float(c))[sel]
            vels[sel] = self.scenario.velocities(float(c))[sel]
        return poses, vels

    def state(self) -> tuple[FloatArray, FloatArray]:
        """True poses (n, 3) and velocities (n, 2) now (module docstring: someone waiting
        keeps the velocity of their schedule)."""
        return self._scheduled()

    def observe(self) -> tuple[FloatArray, FloatArray]:
        """What the robot perceives: the poses with Gaussian noise, and the velocities."""
        poses, vels = self.state()
        opts = self.options
        if opts.noise_xy > 0 or opts.noise_heading > 0:
            poses = poses.copy()
            poses[:, :2] += self.rng.normal(0.0, opts.noise_xy, (len(poses), 2))
            poses[:, 2] += self.rng.normal(0.0, opts.noise_heading, len(poses))
        return poses, vels

    def waiting(self, robot_xy: FloatArray, target: GroupKey | None) -> NDArray[np.bool_]:
        """Who pauses for the robot (Assumption 2): targeted members within
        ``wait_distance``, and whoever paused before while the robot is in their way."""
        if not self.options.wait_for_robot:
            return np.zeros(self.n, dtype=bool)
        poses, vels = self._scheduled()
        members = np.array([self._index[pid] for pid in target or () if pid in self._index],
                           dtype=np.int64)
        near = (np.hypot(poses[:, 0] - robot_xy[0], poses[:, 1] - robot_xy[1])
                < self.options.wait_distance)
        targeted = np.zeros(self.n, dtype=bool)
        targeted[members] = True
        held: NDArray[np.bool_] = near & (targeted | (self.paused
                                                       & self._in_way(poses, vels, robot_xy)))
        return held

    def _in_way(self, poses: FloatArray, vels: FloatArray, robot_xy: FloatArray
                ) -> NDArray[np.bool_]:
        """Whose scheduled walk, straight on from here, would pass the robot's disc closer
        than D_thres (the robot ahead, within D_thres + robot radius of their line)."""
        speed = np.hypot(vels[:, 0], vels[:, 1])
        rel = robot_xy[None, :2] - poses[:, :2]
        with np.errstate(invalid="ignore", divide="ignore"):
            ahead = (rel[:, 0] * vels[:, 0] + rel[:, 1] * vels[:, 1]) / speed
            lateral = np.abs(rel[:, 0] * vels[:, 1] - rel[:, 1] * vels[:, 0]) / speed
        clear = self.scenario.robot.radius + self.scenario.params.d_thres
        out: NDArray[np.bool_] = (speed > 1e-9) & (np.nan_to_num(ahead) > 0) & (
            np.nan_to_num(lateral, nan=np.inf) < clear)
        return out

    def advance(self, dt: float, robot_xy: FloatArray, target: GroupKey | None) -> None:
        """Let ``dt`` seconds pass for everyone who is not waiting."""
        self.paused = self.waiting(robot_xy, target)
        self.clocks = np.where(self.paused, self.clocks, self.clocks + dt)

    def motion_pending(self) -> bool:
        """Someone's scheduled motion is still to come, or what the robot perceives may
        still change: with ``track_groups`` the groups settle
        :attr:`~ompl_social.model.group_tracking.TrackingParams.settle_time` (1.8 s) after
        the last motion (the lag of a walker's detection), so a group formed at the end is
        still seen; the simulation also waits for the tracker to have decided
        (:attr:`~ompl_social.model.group_tracking.GroupTracker.settled`)."""
        settle = TrackingParams().settle_time if self.options.track_groups else 0.0
        return bool(np.any(self.clocks < self.ends + settle))


class Recorder:
    """Samples of the robot, the people, the nearest distance and gaze-space entries."""

    def __init__(self, world: SimWorld, robot_radius: float, params: SocialParams,
                 tolerance: float) -> None:
        self.world = world
        self.robot_radius = robot_radius
        self.params = params
        self.tolerance = tolerance
        self.t: list[float] = []
        self.robot: list[FloatArray] = []
        self.people: list[FloatArray] = []
        self.nearest: list[float] = []
        self.gaze_entries: list[tuple[float, GroupKey, float]] = []

    def sample(self, t: float, pose: FloatArray, gaze: list[GazeWatch]) -> None:
        """Record the state at ``t`` with the robot at ``pose``."""
        poses, _ = self.world.state()
        self.t.append(t)
        self.robot.append(np.array(pose, dtype=float))
        self.people.append(poses)
        if len(poses):
            d = np.hypot(poses[:, 0] - pose[0], poses[:, 1] - pose[1]) - self.robot_radius
            self.nearest.append(float(d.min()))
        else:
            self.nearest.append(math.inf)
        prev = self.robot[-2][:2] if len(self.robot) > 1 else pose[:2]
        for key, members, radius in gaze:
            self._check_entry(t, pose, prev, key, gaze_centre(poses[members], self.params),
                              radius)

    def _check_entry(self, t: float, pose: FloatArray, prev: FloatArray, key: GroupKey,
                     centre: FloatArray, radius: float) -> None:
        depth = radius - float(np.hypot(*(pose[:2] - centre)))
        # an entry is the robot moving into (or deeper into) a gaze space; a group that
        # forms around a standing robot, or the robot leaving one, is not
        was = radius - float(np.hypot(*(prev - centre)))
        if depth > self.tolerance and depth > was + 1e-9:
            last = self.gaze_entries[-1] if self.gaze_entries else None
            if last is None or last[1] != key or t - last[0] > 1.0:
                self.gaze_entries.append((round(t, 4), key, round(depth, 4)))
