"""Online auto-cruise among groups (paper Fig. 6, Sections II.C.3, III and IV.C).

Each cycle perceives the scene (clusters, field, OOPs, gaze spaces via
:func:`~ompl_social.scene.analysis.analyse_scene`), tracks group identity by membership, orders
the unvisited groups with an open TSP tour (:func:`~ompl_social.cruising.tour.visit_order`), plans a
path to the first group's OOP, and drives the robot to the sub-goal where the path leaves
the motion-space circle of radius ``r_rob`` around it; then it perceives again. The target
is re-decided at every sub-goal (``T_ddm = 1`` when it changes). A group is visited when the
robot has reached its OOP, turned to the required heading, and the arrive rate of eq 25 is
at least ``arrive_threshold`` (0.9).

Choices the paper leaves open (DESIGN.md section 6; README "Model notes"):

* Group identity is the set of member ids: the same members are the same group whatever
  the labels; a re-formed group (different member set) is new and is visited again.
* Time advances with the robot's travel at a nominal speed (and, optionally, while it
  stands still planning), so walking people move while the robot travels.
* The paper's Assumption 2 ("the individual will notice the robot and wait for robot's
  arrival") is an option, on by default: members of the target group within
  ``wait_distance`` of the robot pause their timed motion until the group is visited.
* Distance to the nearest person is measured from the robot's disc (centre distance minus
  the robot radius) to the person's centre, and compared with D_thres.
* Gaze-space entry is the robot's centre inside a group's gaze disc by more than
  ``gaze_tolerance``; the disc moves with its members while the robot travels.

References
----------
Mu et al., Fig. 6, Section II.C.3, eq 25, Tables II and III.
"""

from __future__ import annotations

import dataclasses
import gc
import json
import logging
import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from ompl_social.cruising.tour import visit_order
from ompl_social.errors import OmplSocialError
from ompl_social.model.observation import OOP, arrive_rate, gaze_centre
from ompl_social.model.params import SocialParams
from ompl_social.scene.analysis import SceneAnalysis, analyse_scene
from ompl_social.scene.scenario import Scenario

__all__ = [
    "CruiseOptions",
    "CruiseResult",
    "UnicycleOptions",
    "Planner",
    "Arrival",
    "SubGoal",
    "Decision",
    "PlanRecord",
    "Failure",
    "cruise",
    "subgoal_on_circle",
    "make_planner",
    "OnlineCruise",
]

log = logging.getLogger(__name__)

GroupKey = tuple[str, ...]


# ----------------------------------------------------------------------------------------
# Options
# ----------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class UnicycleOptions:
    """A unicycle that tracks the sub-path (instead of perfect path following).

    Pure pursuit on the sub-path with forward speed ``v_max`` (m/s), turn rate limited to
    ``w_max`` (rad/s), integration step ``dt`` (s) and look-ahead distance (m).
    """

    v_max: float = 0.5
    w_max: float = 1.5
    dt: float = 0.05
    lookahead: float = 0.3
    goal_tolerance: float = 0.05

    def __post_init__(self) -> None:
        for name in ("v_max", "w_max", "dt", "lookahead", "goal_tolerance"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"UnicycleOptions.{name} must be a number > 0, got {v!r}")


@dataclass(frozen=True, kw_only=True)
class CruiseOptions:
    """Settings of one cruise (planner, budgets, robot motion, perception noise).

    Attributes
    ----------
    planner : str
        Planner name in :mod:`ompl_social.planning`'s registry (case-insensitive).
    plan_time : float
        Time budget per plan, s.
    improve_time : float or None
        Stop a plan this long (s) after its first solution (None: use the whole budget).
        Only the first r_rob of each path is driven before re-planning, so a short
        improvement phase loses little.
    plan_iterations : int or None
        Stop each plan after this many planner iterations instead (``improve_time`` is then
        not used; ``plan_time`` stays a cap): the same seed then gives the same cruise on
        any machine. Time budgets are machine- and load-dependent.
    seed : int
        Seeds the planner (one derived seed per plan) and the perception noise.
    speed : float
        Nominal robot speed, m/s (perfect path following).
    turn_rate : float
        Turn rate when turning in place to the OOP heading on arrival, rad/s.
    count_planning_time : bool
        If true, scene time also advances while the robot stands still planning.
    max_cycles, max_time : int, float
        Bounds that always end the loop (cycles; scene time in s).
    noise_xy, noise_heading : float
        Standard deviation of Gaussian perception noise on people's positions (m) and
        headings (rad).
    unicycle : UnicycleOptions or None
        Track sub-paths with a unicycle instead of following them perfectly.
    wait_for_robot : bool
        The paper's Assumption 2: members of the target group near the robot wait.
    wait_distance : float
        Distance (m) within which a targeted person waits.
    wait_step : float
        When every group is visited but scheduled motion is still to come, the robot waits
        this long (s) before perceiving again.
    sample_dt : float
        Time step (s) at which distances and gaze spaces are checked along the motion.
    max_plan_failures : int
        A group whose planning fails this many times is given up (recorded).
    rank_from : {"start", "robot"}
        Position from which :func:`~ompl_social.scene.analysis.analyse_scene` ranks each group's
        OOP candidates. A group's gaze space is that of its best-ranked candidate (eq 19:
        R_k = |gamma_k - O_k|), so ranking from the moving robot makes gaze spaces grow and
        shrink as it drives (sealing pockets, making OOPs flicker). "start" (default) ranks
        from the robot's start pose, so each group keeps one gaze space; the goal is still
        the candidate nearest the robot.
    relax_when_stuck : bool
        When no OOP of the target is reachable with gaze spaces grown by the robot radius,
        plan again keeping only the robot's centre out of them (a pocket between two gaze
        spaces may be reachable only that way; the OOPs themselves lie on gaze circles).
    gaze_tolerance : float
        Depth (m) inside a gaze disc that counts as an entry (the robot moving into or
        deeper into it; a group forming around the standing robot is not an entry).
    tour_time : float
        Time limit of the TSP solver for more than 8 groups, s.
    """

    planner: str = "VMDRRTstar"
    plan_time: float = 0.1
    improve_time: float | None = 0.01
    plan_iterations: int | None = None
    seed: int = 0
    speed: float = 0.5
    turn_rate: float = 1.0
    count_planning_time: bool = False
    max_cycles: int = 150
    max_time: float = 600.0
    noise_xy: float = 0.0
    noise_heading: float = 0.0
    unicycle: UnicycleOptions | None = None
    wait_for_robot: bool = True
    wait_distance: float = 3.0
    wait_step: float = 1.0
    sample_dt: float = 0.1
    max_plan_failures: int = 3
    relax_when_stuck: bool = True
    rank_from: str = "start"
    gaze_tolerance: float = 0.05
    tour_time: float = 0.2

    def __post_init__(self) -> None:
        positive = ("plan_time", "speed", "turn_rate", "max_time", "wait_distance",
                    "wait_step", "sample_dt", "tour_time")
        for name in positive:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v <= 0:
                raise ValueError(f"CruiseOptions.{name} must be a number > 0, got {v!r}")
        for name in ("noise_xy", "noise_heading", "gaze_tolerance"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
                    or v < 0:
                raise ValueError(f"CruiseOptions.{name} must be a number >= 0, got {v!r}")
        for name in ("max_cycles", "max_plan_failures"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"CruiseOptions.{name} must be an integer >= 1, got {v!r}")
        if self.plan_iterations is not None and (
                isinstance(self.plan_iterations, bool) or not isinstance(self.plan_iterations, int)
                or self.plan_iterations < 1):
            raise ValueError(f"CruiseOptions.plan_iterations must be None or an integer >= 1, "
                             f"got {self.plan_iterations!r}")
        if self.improve_time is not None and not (
                isinstance(self.improve_time, (int, float)) and self.improve_time >= 0):
            raise ValueError(f"CruiseOptions.improve_time must be None or >= 0, got "
                             f"{self.improve_time!r}")
        if self.rank_from not in ("start", "robot"):
            raise ValueError(f"CruiseOptions.rank_from must be 'start' or 'robot', got "
                             f"{self.rank_from!r}")
        if not isinstance(self.planner, str) or not self.planner:
            raise ValueError(f"CruiseOptions.planner must be a planner name, got "
                             f"{self.planner!r}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


# ----------------------------------------------------------------------------------------
# Planner interface
# ----------------------------------------------------------------------------------------


class Planner(Protocol):
    """What the cruise needs from a planner.

    ``planner(analysis, start_xy, goal_xy, seed, target)`` plans from ``start_xy`` to
    ``goal_xy`` (the OOP of group label ``target`` of ``analysis``) and returns an object
    with ``path`` (ndarray (k, 2) from start to goal), ``vertices`` (int) and optionally
    ``status`` (str) and ``cost`` (float). It raises
    :class:`~ompl_social.errors.PlanningError` when it finds no path.
    """

    def __call__(self, analysis: SceneAnalysis, start_xy: NDArray[np.float64],
                 goal_xy: NDArray[np.float64], seed: int, target: int) -> Any: ...


def make_planner(name: str = "VMDRRTstar", time: float = 0.1, **plan_kw: Any) -> Planner:
    """The OMPL planner ``name`` of :mod:`ompl_social.planning` as a :class:`Planner`.

    Each analysis gets one :class:`~ompl_social.planning.PlanningScene` per target group
    (the target's gaze space is left open), sharing the field's cost grid. When the robot
    starts inside a forbidden set's robot-radius margin (it stands on a gaze circle after
    visiting a group), the path begins with the shortest straight step out of it, see
    :func:`escape_point`. ``plan_kw`` go to :func:`~ompl_social.planning.plan_path`.
    """
    from ompl_social.planning import query as planning

    planning.resolve_planner_name(name)  # PlanningError for an unknown name, up front
    cache: dict[str, Any] = {"field": None, "grid": None, "scenes": {}}

    def plan(analysis: SceneAnalysis, start_xy: NDArray[np.float64],
             goal_xy: NDArray[np.float64], seed: int, target: int) -> Any:
        # a static scene perceived without noise gives the same analysis every cycle:
        # reuse its field cost grid and planning scenes instead of rebuilding them
        fkey = analysis.poses.tobytes()
        if cache["field"] != fkey:
            cache["field"], cache["scenes"] = fkey, {}
            cache["grid"] = planning.PlanningScene.from_analysis(analysis).cost_grid
        key = (analysis.labels.tobytes(), target,
               tuple((g.group, *g.centre.tolist(), g.radius) for g in analysis.gaze_spaces))
        scenes = cache["scenes"]
        if key not in scenes:
            scenes[key] = planning.PlanningScene.from_analysis(analysis, target,
                                                               cost_grid=cache["grid"])
        scene = scenes[key]
        start = np.asarray(start_xy, dtype=float)
        lead = escape_point(scene, start)
        if lead is None:
            raise planning.PlanningError(
                f"start ({start[0]:.2f}, {start[1]:.2f}) is not in free space and no short "
                f"step leaves it: {scene.blocked_by(*start)}")
        res = planning.plan_path(scene, lead, goal_xy, planner=name, time=time, seed=seed,
                                 **plan_kw)
        path = res.path
        if not np.allclose(lead, start):
            path = np.vstack([start, path])
        goal = np.asarray(goal_xy, dtype=float)
        if np.hypot(*(path[-1] - goal)) > 1e-9:
            path = np.vstack([path, goal])  # the goal disc's centre: the OOP itself
        return dataclasses.replace(res, path=path)

    plan.__name__ = f"plan_{name}"
    return plan


def escape_point(scene: Any, start: NDArray[np.float64], max_step: float = 4.0
                 ) -> NDArray[np.float64] | None:
    """``start`` if it is free in ``scene`` (a PlanningScene), else the nearest free point.

    The robot can be in a forbidden set without having moved into it: on the gaze circle
    of the group it just visited (inside the robot-radius margin), or inside the gaze space
    of a group that formed around it. Searches 32 directions at steps of 2.5 cm up to
    ``max_step`` and returns the closest
    point that is free and whose straight segment from ``start`` keeps the robot's centre
    out of every raw gaze disc it is not already in; None when there is none.
    """
    x, y = float(start[0]), float(start[1])
    if scene.clearance(x, y) >= 0.0:
        return np.array([x, y])
    ang = np.linspace(0.0, 2 * np.pi, 32, endpoint=False)
    dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    gz = np.array([(gx, gy, r) for gx, gy, r, _ in scene.gaze]).reshape(-1, 3)
    for step in np.arange(0.025, max_step + 1e-9, 0.025):
        pts = np.array([x, y]) + step * dirs
        ok = scene.clearance_many(pts) >= 0.0
        if not ok.any():
            continue
        best, best_c = None, -math.inf
        for i in np.flatnonzero(ok):
            mid = np.linspace(0, 1, 6)[:, None] * (pts[i] - [x, y]) + [x, y]
            d0 = np.hypot(x - gz[:, 0], y - gz[:, 1]) - gz[:, 2]
            dm = np.hypot(mid[:, None, 0] - gz[None, :, 0],
                          mid[:, None, 1] - gz[None, :, 1]) - gz[None, :, 2]
            if np.any((dm < -scene.gaze_tol) & (d0[None, :] >= -scene.gaze_tol)):
                continue
            c = float(scene.clearance(*pts[i]))
            if c > best_c:
                best, best_c = pts[i], c
        if best is not None:
            return best
    return None


# ----------------------------------------------------------------------------------------
# Result records
# ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Arrival:
    """The robot reached a group's OOP: arrive rate ``A_r`` (eq 25) at ``time``."""

    time: float
    group: GroupKey
    oop: tuple[float, float]
    heading: float
    arrive_rate: float
    visited: bool


@dataclass(frozen=True)
class SubGoal:
    """A sub-goal: where the path to ``target`` left the circle r_rob (or its OOP)."""

    time: float
    position: tuple[float, float]
    target: GroupKey
    at_oop: bool


@dataclass(frozen=True)
class Decision:
    """The target chosen at a sub-goal; ``tddm`` is 1 when it changed (Fig. 9(b))."""

    time: float
    target: GroupKey
    tddm: int
    order: tuple[GroupKey, ...]


@dataclass(frozen=True)
class PlanRecord:
    """One planner call: wall time, vertices, status, path length and cost."""

    time: float
    target: GroupKey
    start: tuple[float, float]
    goal: tuple[float, float]
    planning_time: float
    vertices: int
    status: str
    length: float
    cost: float


@dataclass(frozen=True)
class Failure:
    """Something that went wrong without ending the cruise (no OOP, planning failed...)."""

    time: float
    kind: str
    group: GroupKey
    message: str


@dataclass(frozen=True, eq=False)
class CruiseResult:
    """Everything recorded during one cruise, with the paper's summary metrics.

    Attributes
    ----------
    times : ndarray of shape (T,)
        Sample times, s.
    robot : ndarray of shape (T, 3)
        Robot pose (x, y, heading) at each sample.
    people : ndarray of shape (T, n, 3)
        True poses of the people at each sample.
    nearest : ndarray of shape (T,)
        Distance from the robot's disc to the nearest person's centre (Fig. 9(a)).
    success : bool
        Every group of the final scene that has an admissible OOP visited (A_r >=
        threshold), no gaze-space entry, nearest distance never below D_thres, and the
        loop ended normally. Groups without an admissible OOP at the end (nobody could
        observe them) are listed in ``unobservable`` and in ``failures``.
    """

    scenario: str
    people_ids: tuple[str, ...]
    r_rob: float
    d_thres: float
    options: CruiseOptions
    times: NDArray[np.float64]
    robot: NDArray[np.float64]
    people: NDArray[np.float64]
    nearest: NDArray[np.float64]
    arrivals: tuple[Arrival, ...]
    subgoals: tuple[SubGoal, ...]
    decisions: tuple[Decision, ...]
    plans: tuple[PlanRecord, ...]
    failures: tuple[Failure, ...]
    gaze_entries: tuple[tuple[float, GroupKey, float], ...]
    groups_seen: tuple[GroupKey, ...]
    final_groups: tuple[GroupKey, ...]
    unobservable: tuple[GroupKey, ...]
    visited: tuple[GroupKey, ...]
    oops_visited: tuple[tuple[float, float], ...]
    cycles: int
    end_reason: str
    wall_time: float = 0.0
    #: the last perception (groups, field, OOPs) for figures; not serialised
    final_scene: SceneAnalysis | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    # --- summary metrics -------------------------------------------------------------
    @property
    def all_visited(self) -> bool:
        """Every final group that has an admissible OOP was visited (see ``unobservable``)."""
        return set(self.final_groups) - set(self.unobservable) <= set(self.visited)

    @property
    def min_distance(self) -> float:
        return float(self.nearest.min()) if len(self.nearest) else math.inf

    @property
    def success(self) -> bool:
        return (self.end_reason == "done" and self.all_visited and not self.gaze_entries
                and self.min_distance >= self.d_thres)

    @property
    def path_length(self) -> float:
        d = np.diff(self.robot[:, :2], axis=0)
        return float(np.hypot(d[:, 0], d[:, 1]).sum()) if len(d) else 0.0

    @property
    def planning_time(self) -> float:
        return float(sum(p.planning_time for p in self.plans))

    @property
    def vertices(self) -> int:
        return int(sum(p.vertices for p in self.plans))

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0]) if len(self.times) else 0.0

    @property
    def tddm(self) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Decision times and T_ddm values (Fig. 9(b))."""
        return (np.array([d.time for d in self.decisions]),
                np.array([d.tddm for d in self.decisions], dtype=np.int64))

    def summary(self) -> dict[str, Any]:
        return {
            "scenario": self.scenario,
            "success": self.success,
            "all_visited": self.all_visited,
            "unobservable": ["+".join(g) for g in self.unobservable],
            "gaze_entries": len(self.gaze_entries),
            "min_distance": round(self.min_distance, 4),
            "d_thres": self.d_thres,
            "r_rob": self.r_rob,
            "path_length": round(self.path_length, 4),
            "planning_time": round(self.planning_time, 4),
            "vertices": self.vertices,
            "plans": len(self.plans),
            "subgoals": len(self.subgoals),
            "arrivals": sum(a.visited for a in self.arrivals),
            "tddm_changes": int(sum(d.tddm for d in self.decisions)),
            "duration": round(self.duration, 3),
            "cycles": self.cycles,
            "end_reason": self.end_reason,
            "failures": len(self.failures),
            "wall_time": round(self.wall_time, 3),
        }

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict: summary, events and trajectories."""

        def rec(x: Any) -> Any:
            d = dataclasses.asdict(x)
            return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}

        return {
            "summary": self.summary(),
            "options": self.options.to_dict(),
            "people_ids": list(self.people_ids),
            "arrivals": [rec(a) for a in self.arrivals],
            "subgoals": [rec(s) for s in self.subgoals],
            "decisions": [{**rec(d), "order": [list(o) for o in d.order]}
                          for d in self.decisions],
            "plans": [rec(p) for p in self.plans],
            "failures": [rec(f) for f in self.failures],
            "gaze_entries": [{"time": t, "group": list(g), "depth": d}
                             for t, g, d in self.gaze_entries],
            "groups_seen": [list(g) for g in self.groups_seen],
            "final_groups": [list(g) for g in self.final_groups],
            "unobservable": [list(g) for g in self.unobservable],
            "visited": [list(g) for g in self.visited],
            "trajectory": {
                "t": np.round(self.times, 4).tolist(),
                "robot": np.round(self.robot, 4).tolist(),
                "nearest": np.round(self.nearest, 4).tolist(),
                "people": np.round(self.people, 4).tolist(),
            },
        }

    def to_json(self, indent: int | None = None) -> str:
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False, default=float)


# ----------------------------------------------------------------------------------------
# Geometry helpers
# ----------------------------------------------------------------------------------------


def subgoal_on_circle(path: NDArray[np.float64], radius: float
                      ) -> tuple[NDArray[np.float64], bool]:
    """Cut ``path`` where it first leaves the circle of ``radius`` around its start.

    Returns the sub-path (start ... sub-goal), shape (m, 2), and whether the sub-goal is
    the path's end (the whole path stays inside the circle).

    Examples
    --------
    >>> sub, at_end = subgoal_on_circle(np.array([[0.0, 0.0], [4.0, 0.0]]), 1.9)
    >>> sub[-1].tolist(), at_end
    ([1.9, 0.0], False)
    """
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    c = p[0]
    for i in range(len(p) - 1):
        a, b = p[i], p[i + 1]
        if np.hypot(*(b - c)) < radius:
            continue
        # solve |a + s (b - a) - c| = radius for the s in [0, 1] where the path leaves
        d, f = b - a, a - c
        qa, qb, qc = d @ d, 2 * (f @ d), f @ f - radius * radius
        if qa <= 0:
            continue
        disc = max(qb * qb - 4 * qa * qc, 0.0)
        s = float(np.clip((-qb + math.sqrt(disc)) / (2 * qa), 0.0, 1.0))
        return np.vstack([p[: i + 1], a + s * d]), False
    return p, True


def _polyline_samples(sub: NDArray[np.float64], step: float
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Points every ``step`` m along ``sub`` (and its end), with the heading of travel."""
    seg = np.diff(sub, axis=0)
    lens = np.hypot(seg[:, 0], seg[:, 1])
    keep = lens > 1e-9
    seg, lens, starts = seg[keep], lens[keep], sub[:-1][keep]
    if len(seg) == 0:
        return np.zeros((0, 2)), np.zeros(0)
    cum = np.concatenate([[0.0], np.cumsum(lens)])
    total = cum[-1]
    s = np.append(np.arange(step, total, step), total)
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    u = (s - cum[idx]) / lens[idx]
    pts = starts[idx] + u[:, None] * seg[idx]
    heads = np.arctan2(seg[idx, 1], seg[idx, 0])
    return pts, heads


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


# ----------------------------------------------------------------------------------------
# The loop
# ----------------------------------------------------------------------------------------


class _World:
    """Ground truth: people on their timed motion (with per-person clocks for waiting)."""

    def __init__(self, scenario: Scenario) -> None:
        self.sc = scenario
        self.n = len(scenario.people)
        self.clocks = np.zeros(self.n)
        self.ends = np.array([p.waypoints[-1].t if p.waypoints else 0.0
                              for p in scenario.people])

    def state(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        poses = np.zeros((self.n, 3))
        vels = np.zeros((self.n, 2))
        for c in np.unique(self.clocks):
            sel = self.clocks == c
            poses[sel] = self.sc.poses(float(c))[sel]
            vels[sel] = self.sc.velocities(float(c))[sel]
        return poses, vels

    def advance(self, dt: float, waiting: NDArray[np.bool_]) -> None:
        self.clocks = np.where(waiting, self.clocks, self.clocks + dt)

    def motion_pending(self) -> bool:
        return bool(np.any(self.clocks < self.ends))


class _Recorder:
    def __init__(self, world: _World, robot_r: float) -> None:
        self.world = world
        self.robot_r = robot_r
        self.t: list[float] = []
        self.robot: list[NDArray[np.float64]] = []
        self.people: list[NDArray[np.float64]] = []
        self.nearest: list[float] = []
        self.gaze_entries: list[tuple[float, GroupKey, float]] = []

    def sample(self, t: float, pose: NDArray[np.float64],
               gaze: list[tuple[GroupKey, NDArray[np.int64], float]], tol: float,
               params: SocialParams) -> None:
        poses, _ = self.world.state()
        self.t.append(t)
        self.robot.append(np.array(pose, dtype=float))
        self.people.append(poses)
        if len(poses):
            d = np.hypot(poses[:, 0] - pose[0], poses[:, 1] - pose[1]) - self.robot_r
            self.nearest.append(float(d.min()))
        else:
            self.nearest.append(math.inf)
        prev = self.robot[-2][:2] if len(self.robot) > 1 else pose[:2]
        for key, members, radius in gaze:
            centre = gaze_centre(poses[members], params)
            depth = radius - float(np.hypot(*(pose[:2] - centre)))
            # an entry is the robot moving into (or deeper into) a gaze space; a group that
            # forms around a standing robot, or the robot leaving one, is not
            was = radius - float(np.hypot(*(prev - centre)))
            if depth > tol and depth > was + 1e-9:
                if not self.gaze_entries or self.gaze_entries[-1][1] != key \
                        or t - self.gaze_entries[-1][0] > 1.0:
                    self.gaze_entries.append((round(t, 4), key, round(depth, 4)))


def _nearest(cands: list[OOP], pose: NDArray[np.float64]) -> OOP:
    return min(cands, key=lambda c: float(np.hypot(*(c.position - pose[:2]))))


def _relax_gaze(scene: SceneAnalysis, robot_xy: NDArray[np.float64], robot_r: float,
                target: int, every: bool = False) -> SceneAnalysis:
    """``scene`` with the gaze spaces the robot stands on shrunk by its radius.

    The planner grows every non-target gaze disc by the robot radius. Right after a visit
    the robot stands on that group's gaze circle, inside the grown disc; growing it would
    trap the robot in pockets it reached legitimately (with the disc open as the target).
    For such discs (robot centre outside the raw disc but inside the grown one) the robot
    centre is kept out of the raw disc instead, exactly as on the way in. With ``every``,
    all non-target gaze discs get that treatment (used when no OOP is reachable otherwise:
    the robot body may then graze a gaze circle, its centre never enters).
    """
    out, changed = [], False
    for gs in scene.gaze_spaces:
        d = float(np.hypot(*(robot_xy - gs.centre)))
        if gs.group != target and gs.radius - 1e-6 <= d and (every or d < gs.radius + robot_r):
            out.append(dataclasses.replace(gs, radius=gs.radius - robot_r))
            changed = True
        else:
            out.append(gs)
    return dataclasses.replace(scene, gaze_spaces=tuple(out)) if changed else scene


def _group_key(scene: SceneAnalysis, k: int) -> GroupKey:
    ids = scene.scenario.ids
    return tuple(sorted(ids[i] for i in scene.members(k)))


def cruise(scenario: Scenario, params: SocialParams | None = None,
           options: CruiseOptions | None = None, *, planner: Planner | None = None,
           progress: Callable[[str], None] | None = None) -> CruiseResult:
    """Cruise among the groups of ``scenario`` (paper Fig. 6) and record what happened.

    Parameters
    ----------
    scenario : Scenario
        Map, obstacles, people (static or on timed waypoints) and the robot's start.
    params : SocialParams, optional
        Model parameters (``r_rob``, ``d_thres``, ``arrive_threshold`` ...); defaults to
        ``scenario.params``.
    options : CruiseOptions, optional
        Planner, budgets, seed, speed, bounds, noise, unicycle.
    planner : Planner, optional
        A custom planner callable; by default the OMPL planner ``options.planner`` from
        :mod:`ompl_social.planning` with budget ``options.plan_time``.
    progress : callable, optional
        Called with a short message at each cycle (for logging UIs).

    Returns
    -------
    CruiseResult
        Always returned: planning failures, groups without an admissible OOP and hitting
        ``max_cycles`` / ``max_time`` are recorded in it, never raised.

    Raises
    ------
    PlanningError
        Only for an unknown planner name (before the cruise starts).
    """
    wall0 = _time.perf_counter()
    opts = options or CruiseOptions()
    params = params or scenario.params
    if scenario.params is not params:
        scenario = dataclasses.replace(scenario, params=params)
    if planner is not None:
        plan_fn = planner
    elif opts.plan_iterations is not None:
        plan_fn = make_planner(opts.planner, opts.plan_time, iterations=opts.plan_iterations)
    else:
        plan_fn = make_planner(opts.planner, opts.plan_time, improve_time=opts.improve_time)
    # the planner glue runs gc.collect() at every query; freezing what exists now (modules,
    # scenario) keeps those collections cheap. Undone before returning.
    gc.freeze()
    try:
        return _cruise(scenario, params, opts, plan_fn, progress, wall0)
    finally:
        gc.unfreeze()


def _cruise(scenario: Scenario, params: SocialParams, opts: CruiseOptions, plan_fn: Planner,
            progress: Callable[[str], None] | None, wall0: float) -> CruiseResult:
    rng = np.random.default_rng(opts.seed)
    world = _World(scenario)
    rec = _Recorder(world, scenario.robot.radius)
    thr = params.arrive_threshold

    arrivals: list[Arrival] = []
    subgoals: list[SubGoal] = []
    decisions: list[Decision] = []
    plans: list[PlanRecord] = []
    failures: list[Failure] = []
    seen: dict[GroupKey, None] = {}
    visited: dict[GroupKey, None] = {}
    oops_visited: list[tuple[float, float]] = []
    fail_count: dict[GroupKey, int] = {}
    given_up: set[GroupKey] = set()
    no_oop_reported: set[GroupKey] = set()
    failed_goals: dict[GroupKey, list[NDArray[np.float64]]] = {}
    deferred: set[GroupKey] = set()

    t = 0.0
    pose = scenario.robot_pose.astype(float)
    target: GroupKey | None = None
    target_members = np.zeros(0, dtype=np.int64)
    pending: tuple[GroupKey, OOP] | None = None
    cycles = 0
    end_reason = "done"

    def perceive() -> SceneAnalysis:
        poses, vels = world.state()
        if opts.noise_xy > 0 or opts.noise_heading > 0:
            poses = poses.copy()
            poses[:, :2] += rng.normal(0.0, opts.noise_xy, (len(poses), 2))
            poses[:, 2] += rng.normal(0.0, opts.noise_heading, len(poses))
        ref = scenario.robot_pose if opts.rank_from == "start" else pose
        return analyse_scene(scenario, t, poses=poses, velocities=vels, robot=ref,
                             params=params)

    def gaze_list(scene: SceneAnalysis, target_oop: OOP | None
                  ) -> list[tuple[GroupKey, NDArray[np.int64], float]]:
        out = []
        for gs in scene.gaze_spaces:
            radius = gs.radius
            out.append((_group_key(scene, gs.group), scene.members(gs.group), radius))
        return out

    def waiting(robot_xy: NDArray[np.float64]) -> NDArray[np.bool_]:
        w = np.zeros(world.n, dtype=bool)
        if not opts.wait_for_robot or target is None or len(target_members) == 0:
            return w
        poses, _ = world.state()
        d = np.hypot(poses[target_members, 0] - robot_xy[0],
                     poses[target_members, 1] - robot_xy[1])
        w[target_members[d < opts.wait_distance]] = True
        return w

    def move_through(points: NDArray[np.float64], headings: NDArray[np.float64],
                     dts: NDArray[np.float64], gaze: list) -> None:
        nonlocal t, pose
        for p, h, dt in zip(points, headings, dts, strict=True):
            world.advance(float(dt), waiting(pose[:2]))
            t += float(dt)
            pose = np.array([p[0], p[1], h])
            rec.sample(t, pose, gaze, opts.gaze_tolerance, params)

    def stand(duration: float, gaze: list, heading_to: float | None = None) -> None:
        """Stand (or turn in place towards ``heading_to``) for ``duration`` s."""
        n = max(1, math.ceil(duration / opts.sample_dt - 1e-9))
        h0 = pose[2]
        dh = 0.0 if heading_to is None else _wrap(heading_to - h0)
        pts = np.repeat(pose[None, :2], n, axis=0)
        heads = h0 + dh * np.arange(1, n + 1) / n
        move_through(pts, heads, np.full(n, duration / n), gaze)

    scene = perceive()
    rec.sample(t, pose, gaze_list(scene, None), opts.gaze_tolerance, params)

    while True:
        if cycles >= opts.max_cycles:
            end_reason = "max_cycles"
            break
        if t >= opts.max_time:
            end_reason = "max_time"
            break
        cycles += 1
        groups = {_group_key(scene, k): k for k in range(scene.n_groups)}
        for key in groups:
            seen.setdefault(key, None)

        # arrival check: the previous move ended at the target's OOP, heading turned
        if pending is not None:
            key, old = pending
            pending = None
            k = groups.get(key)
            cands = scene.oops[k] if k is not None else []
            if cands:
                rates = [arrive_rate(pose, c) for c in cands]
                j = int(np.argmax(rates))
                ar, c = rates[j], cands[j]
            else:
                ar, c = arrive_rate(pose, old), old
            ok = ar >= thr
            arrivals.append(Arrival(round(t, 4), key, (float(c.position[0]),
                                    float(c.position[1])), float(c.heading), float(ar), ok))
            if ok:
                visited.setdefault(key, None)
                oops_visited.append((float(c.position[0]), float(c.position[1])))
                log.info("t=%.1f visited %s (A_r=%.3f)", t, "+".join(key), ar)

        for key, k in groups.items():
            if not scene.oops[k] and key not in no_oop_reported:
                no_oop_reported.add(key)
                failures.append(Failure(round(t, 4), "no_oop", key,
                                        "the group has no admissible observation position"))
        # a target whose OOP vanished on the way is deferred to the end of the tour, so the
        # robot does not swing between two groups whose OOPs exclude each other
        if target is not None and target in groups and not scene.oops[groups[target]]:
            deferred.add(target)
        todo_all = [key for key, k in groups.items()
                    if key not in visited and key not in given_up and scene.oops[k]]
        todo = [key for key in todo_all if key not in deferred] or todo_all
        if not todo:
            if world.motion_pending() and t + opts.wait_step <= opts.max_time:
                target, target_members = None, np.zeros(0, dtype=np.int64)
                stand(opts.wait_step, gaze_list(scene, None))
                scene = perceive()
                continue
            end_reason = "done"
            break

        # decide: the first group of the open tour over the unvisited groups' OOPs
        goals = np.array([_nearest(scene.oops[groups[key]], pose).position for key in todo])
        order = visit_order(pose[:2], goals, time_limit=opts.tour_time)
        new_target = todo[order[0]]
        tddm = int(new_target != target)
        target = new_target
        target_members = scene.members(groups[target])
        decisions.append(Decision(round(t, 4), target, tddm,
                                  tuple(todo[i] for i in order)))
        if progress is not None:
            progress(f"t={t:.1f}s target {'+'.join(target)}")

        # plan to the target's best candidate OOP, then the others
        path = None
        chosen: OOP | None = None
        cands = sorted(scene.oops[groups[target]],
                       key=lambda c: float(np.hypot(*(c.position - pose[:2]))))
        bad = failed_goals.get(target, [])
        # candidates that failed before go last (a narrow approach the budget misses)
        cands.sort(key=lambda c: any(np.hypot(*(c.position - b)) < 0.3 for b in bad))
        # first with gaze spaces grown by the robot radius (the planner's rule, except the
        # circles the robot stands on); if no candidate is reachable, once more with every
        # other gaze space kept clear of the robot's centre only (see _relax_gaze)
        for relax_all in (False, True):
            plan_scene = _relax_gaze(scene, pose[:2], scenario.robot.radius, groups[target],
                                     every=relax_all)
            for ci, cand in enumerate(cands):
                seed = (opts.seed * 1_000_003 + cycles * 101 + ci) % (2**31 - 1)
                t0 = _time.perf_counter()
                try:
                    res = plan_fn(plan_scene, pose[:2].copy(), cand.position.copy(), seed,
                                  groups[target])
                    err = None
                except OmplSocialError as exc:
                    res, err = None, str(exc)
                wall = _time.perf_counter() - t0
                p = None if res is None else np.asarray(getattr(res, "path", []), dtype=float)
                status = err if res is None else str(getattr(res, "status", "ok"))
                if relax_all:
                    status += " (gaze spaces relaxed)"
                ok = p is not None and p.ndim == 2 and len(p) >= 2 and bool(
                    getattr(res, "solved", True))
                length = float(np.hypot(*np.diff(p, axis=0).T).sum()) if ok else 0.0
                plans.append(PlanRecord(round(t, 4), target, (float(pose[0]), float(pose[1])),
                                        (float(cand.position[0]), float(cand.position[1])),
                                        wall, int(getattr(res, "vertices", 0) or 0), status,
                                        length, float(getattr(res, "cost", length) or 0.0)))
                if opts.count_planning_time:
                    stand(wall, gaze_list(scene, cand))
                if ok:
                    path, chosen = p, cand
                    break
                failed_goals.setdefault(target, []).append(cand.position.copy())
            if path is not None or not opts.relax_when_stuck:
                break
        if path is None or chosen is None:
            fail_count[target] = fail_count.get(target, 0) + 1
            failures.append(Failure(round(t, 4), "planning", target,
                                    f"no path to any OOP of the group ({plans[-1].status})"))
            if fail_count[target] >= opts.max_plan_failures:
                given_up.add(target)
                failures.append(Failure(round(t, 4), "given_up", target,
                                        f"planning failed {fail_count[target]} times"))
            stand(opts.wait_step, gaze_list(scene, None))
            scene = perceive()
            continue

        # sub-goal on the motion-space circle, then move there
        path[0] = pose[:2]
        sub, at_oop = subgoal_on_circle(path, params.r_rob)
        gaze = gaze_list(scene, chosen)
        subgoals.append(SubGoal(round(t, 4), (float(sub[-1][0]), float(sub[-1][1])),
                                target, at_oop))
        if opts.unicycle is None:
            pts, heads = _polyline_samples(sub, opts.speed * opts.sample_dt)
            if len(pts):
                seg = np.hypot(*np.diff(np.vstack([pose[:2], pts]), axis=0).T)
                move_through(pts, heads, seg / opts.speed, gaze)
        else:
            _unicycle_follow(sub, opts.unicycle, opts.sample_dt,
                             lambda p, h, dt, g=gaze: move_through(
                                 p[None, :], np.array([h]), np.array([dt]), g),
                             lambda: pose)
        if at_oop:
            turn = abs(_wrap(chosen.heading - pose[2]))
            stand(max(turn / opts.turn_rate, opts.sample_dt), gaze, chosen.heading)
            pending = (target, chosen)
        scene = perceive()

    final = tuple(_group_key(scene, k) for k in range(scene.n_groups))
    return CruiseResult(
        scenario=scenario.name,
        people_ids=scenario.ids,
        r_rob=params.r_rob,
        d_thres=params.d_thres,
        options=opts,
        times=np.array(rec.t),
        robot=np.array(rec.robot).reshape(-1, 3),
        people=np.array(rec.people).reshape(len(rec.t), world.n, 3),
        nearest=np.array(rec.nearest),
        arrivals=tuple(arrivals),
        subgoals=tuple(subgoals),
        decisions=tuple(decisions),
        plans=tuple(plans),
        failures=tuple(failures),
        gaze_entries=tuple(rec.gaze_entries),
        groups_seen=tuple(seen),
        final_groups=final,
        unobservable=tuple(_group_key(scene, k) for k in range(scene.n_groups)
                           if not scene.oops[k]),
        visited=tuple(visited),
        oops_visited=tuple(oops_visited),
        cycles=cycles,
        end_reason=end_reason,
        wall_time=_time.perf_counter() - wall0,
        final_scene=scene,
    )


def _unicycle_follow(sub: NDArray[np.float64], u: UnicycleOptions, sample_dt: float,
                     emit: Callable[[NDArray[np.float64], float, float], None],
                     get_pose: Callable[[], NDArray[np.float64]]) -> None:
    """Pure pursuit along ``sub`` with speed and turn-rate limits; emits samples."""
    goal = sub[-1]
    length = float(np.hypot(*np.diff(sub, axis=0).T).sum())
    max_steps = int(math.ceil(3.0 * (length / u.v_max + math.pi / u.w_max) / u.dt)) + 10
    x, y, th = (float(v) for v in get_pose())
    dense, _ = _polyline_samples(sub, 0.02)
    dense = np.vstack([sub[:1], dense])
    k = 0  # progress index along the densified sub-path (never goes back)
    win = max(2, int(math.ceil(4 * u.lookahead / 0.02)))
    acc = 0.0
    for _ in range(max_steps):
        if math.hypot(goal[0] - x, goal[1] - y) <= u.goal_tolerance:
            break
        hi = min(len(dense), k + win)
        k += int(np.argmin(np.hypot(dense[k:hi, 0] - x, dense[k:hi, 1] - y)))
        j = min(len(dense) - 1, k + int(round(u.lookahead / 0.02)))
        tx, ty = dense[j]
        err = _wrap(math.atan2(ty - y, tx - x) - th)
        w = float(np.clip(2.5 * err, -u.w_max, u.w_max))
        dist_goal = math.hypot(goal[0] - x, goal[1] - y)
        v = u.v_max * max(math.cos(err), 0.0) * min(1.0, dist_goal / max(u.lookahead, 1e-9))
        v = max(v, 0.0)
        x += v * math.cos(th) * u.dt
        y += v * math.sin(th) * u.dt
        th = _wrap(th + w * u.dt)
        acc += u.dt
        if acc >= sample_dt - 1e-12:
            emit(np.array([x, y]), th, acc)
            acc = 0.0
    if acc > 0:
        emit(np.array([x, y]), th, acc)


# ----------------------------------------------------------------------------------------
# Online cruise: the same decisions driven by live poses (hardware bridge)
# ----------------------------------------------------------------------------------------


class OnlineCruise:
    """The Fig. 6 loop driven by live poses, one :meth:`step` per perception.

    Where :func:`cruise` simulates the world, this class is told where the robot and the
    people are (motion capture) and answers with the sub-path to follow next. It keeps the
    tour state: which groups (by member ids, so a re-formed group is new) are visited, the
    current target and sub-path. It re-decides at every sub-goal, like :func:`cruise`, and
    also after ``replan_period`` seconds on the same sub-path, so a path that people walked
    into is replaced soon.

    Parameters
    ----------
    scenario : Scenario
        Map, obstacles, robot radius and parameters; its people are replaced by the live
        ones at every step.
    params : SocialParams, optional
    options : CruiseOptions, optional
        Planner and budgets (``planner``, ``plan_time``, ``improve_time``, ``seed``).
    planner : Planner, optional
        A custom planner callable (see :class:`Planner`).
    arrive_radius : float
        Distance (m) from an OOP within which the arrive rate A_r (eq 25) is checked; the
        group is visited once A_r >= ``arrive_threshold``. While the current sub-path ends
        at an OOP, :attr:`goal_heading` is that OOP's required heading, which the bridge's
        tracker turns to on arrival.
    replan_period : float
        Seconds after which the current sub-path is re-planned even if not finished.

    Examples
    --------
    ``hardware`` calls it as ``OnlineCruise(scenario).step(robot, people, t)``; ``people``
    is a mapping of person id to (x, y, heading), or an (n, 3) array in scenario order.
    """

    def __init__(self, scenario: Scenario, params: SocialParams | None = None,
                 options: CruiseOptions | None = None, *, planner: Planner | None = None,
                 arrive_radius: float = 0.25, replan_period: float = 1.0) -> None:
        self.params = params or scenario.params
        self.scenario = dataclasses.replace(scenario, params=self.params)
        self.options = options or CruiseOptions()
        opts = self.options
        if planner is not None:
            self._plan = planner
        elif opts.plan_iterations is not None:
            self._plan = make_planner(opts.planner, opts.plan_time,
                                      iterations=opts.plan_iterations)
        else:
            self._plan = make_planner(opts.planner, opts.plan_time,
                                      improve_time=opts.improve_time)
        if not (arrive_radius > 0 and replan_period > 0):
            raise ValueError("arrive_radius and replan_period must be > 0")
        self.arrive_radius = float(arrive_radius)
        self.replan_period = float(replan_period)
        self.visited: dict[GroupKey, None] = {}
        self.arrivals: list[Arrival] = []
        self.decisions: list[Decision] = []
        self.plans: list[PlanRecord] = []
        self.failures: list[Failure] = []
        self.target: GroupKey | None = None
        #: heading (rad) to face at the end of the current sub-path when it ends at an OOP
        self.goal_heading: float | None = None
        self._goal: OOP | None = None
        self._sub: NDArray[np.float64] | None = None
        self._sub_t = -math.inf
        self._prev: tuple[float, dict[str, NDArray[np.float64]]] | None = None
        self._steps = 0

    # -- perception ----------------------------------------------------------------------

    def _people(self, people: Any) -> dict[str, NDArray[np.float64]]:
        if isinstance(people, dict):
            out = {str(k): np.asarray(v, dtype=float).reshape(-1)[:3] for k, v in people.items()}
        else:
            arr = np.asarray(people, dtype=float).reshape(-1, 3)
            ids = self.scenario.ids
            if len(arr) != len(ids):
                raise ValueError(f"got {len(arr)} people for a scenario of {len(ids)}; pass a "
                                 "mapping of id to (x, y, heading) instead")
            out = dict(zip(ids, arr, strict=True))
        for pid, pose in out.items():
            if pose.shape != (3,) or not np.all(np.isfinite(pose)):
                raise ValueError(f"person {pid!r}: pose must be 3 finite numbers, got {pose}")
        return out

    def _perceive(self, robot: NDArray[np.float64], people: dict[str, NDArray[np.float64]],
                  t: float) -> SceneAnalysis:
        from ompl_social.scene.scenario import Person

        ids = sorted(people)
        poses = np.array([people[i] for i in ids]).reshape(-1, 3)
        vels = np.zeros((len(ids), 2))
        if self._prev is not None and t > self._prev[0]:
            dt = t - self._prev[0]
            for j, pid in enumerate(ids):
                old = self._prev[1].get(pid)
                if old is not None:
                    vels[j] = (poses[j, :2] - old[:2]) / dt
        self._prev = (t, {i: people[i].copy() for i in ids})
        live = dataclasses.replace(
            self.scenario,
            people=tuple(Person(i, float(p[0]), float(p[1]), float(p[2])) for i, p in
                         zip(ids, poses, strict=True)),
            robot=dataclasses.replace(self.scenario.robot, x=float(robot[0]),
                                      y=float(robot[1]), heading=float(robot[2])))
        return analyse_scene(live, t, poses=poses, velocities=vels,
                             robot=self.scenario.robot_pose, params=self.params)

    # -- the step ------------------------------------------------------------------------

    def step(self, robot: Any, people: Any, t: float) -> NDArray[np.float64] | None:
        """Perceive, decide and plan; return the sub-path to follow, or None when done.

        Parameters
        ----------
        robot : array_like of shape (3,)
            Robot x, y (m) and heading (rad) in the scenario's frame.
        people : mapping of str to (x, y, heading), or array_like of shape (n, 3)
        t : float
            Seconds since the start (monotonic).

        Returns
        -------
        ndarray of shape (k, 2) or None
            From the robot's position to the next sub-goal (on the circle of radius
            ``r_rob`` or the target's OOP). A path of two equal points means "stay" (no
            path found this time); None means every observable group is visited.
        """
        pose = np.asarray(robot, dtype=float).reshape(-1)[:3]
        if pose.shape != (3,) or not np.all(np.isfinite(pose)):
            raise ValueError(f"robot pose must be 3 finite numbers, got {robot!r}")
        t = float(t)
        self._steps += 1
        scene = self._perceive(pose, self._people(people), t)
        groups = {_group_key(scene, k): k for k in range(scene.n_groups)}

        # arrival: near an OOP of the target (the group as it is now)
        if self.target is not None and self.target in groups:
            cands = scene.oops[groups[self.target]]
            if cands:
                c = _nearest(cands, pose)
                ar = arrive_rate(pose, c)
                if float(np.hypot(*(c.position - pose[:2]))) <= self.arrive_radius \
                        and ar >= self.params.arrive_threshold:
                    self.arrivals.append(Arrival(round(t, 4), self.target,
                                                 (float(c.position[0]), float(c.position[1])),
                                                 float(c.heading), float(ar), True))
                    self.visited.setdefault(self.target, None)
                    log.info("t=%.1f visited %s (A_r=%.3f)", t, "+".join(self.target), ar)
                    self._sub, self.goal_heading = None, None

        todo = [key for key, k in groups.items() if key not in self.visited and scene.oops[k]]
        if not todo:
            self.target, self._sub, self.goal_heading = None, None, None
            return None

        # at the target's OOP: hold position while the tracker turns to the required heading
        if (self._goal is not None and self.goal_heading is not None and self.target in todo
                and float(np.hypot(*(self._goal.position - pose[:2]))) <= self.arrive_radius):
            return np.array([pose[:2], self._goal.position])

        # keep following the current sub-path until its end or the re-plan period
        if self._sub is not None and self.target in todo and t - self._sub_t < self.replan_period:
            if float(np.hypot(*(self._sub[-1] - pose[:2]))) > 0.15:
                return self._remaining(pose[:2])

        goals = np.array([_nearest(scene.oops[groups[key]], pose).position for key in todo])
        order = visit_order(pose[:2], goals, time_limit=self.options.tour_time)
        new_target = todo[order[0]]
        self.decisions.append(Decision(round(t, 4), new_target, int(new_target != self.target),
                                       tuple(todo[i] for i in order)))
        self.target = new_target
        k = groups[new_target]
        cands = sorted(scene.oops[k], key=lambda c: float(np.hypot(*(c.position - pose[:2]))))
        for relax_all in (False, True):
            plan_scene = _relax_gaze(scene, pose[:2], self.scenario.robot.radius, k,
                                     every=relax_all)
            for ci, cand in enumerate(cands):
                seed = (self.options.seed * 1_000_003 + self._steps * 101 + ci) % (2**31 - 1)
                t0 = _time.perf_counter()
                try:
                    res, err = self._plan(plan_scene, pose[:2].copy(), cand.position.copy(),
                                          seed, k), None
                except OmplSocialError as exc:
                    res, err = None, str(exc)
                wall = _time.perf_counter() - t0
                path = None if res is None else np.asarray(res.path, dtype=float)
                self.plans.append(PlanRecord(
                    round(t, 4), new_target, (float(pose[0]), float(pose[1])),
                    (float(cand.position[0]), float(cand.position[1])), wall,
                    int(getattr(res, "vertices", 0) or 0),
                    err if res is None else str(getattr(res, "status", "ok")),
                    0.0 if path is None else float(np.hypot(*np.diff(path, axis=0).T).sum()),
                    float(getattr(res, "cost", 0.0) or 0.0)))
                if path is not None and path.ndim == 2 and len(path) >= 2:
                    path[0] = pose[:2]
                    self._sub, at_oop = subgoal_on_circle(path, self.params.r_rob)
                    self._sub_t = t
                    self._goal = cand
                    self.goal_heading = float(cand.heading) if at_oop else None
                    return self._sub.copy()
        self.failures.append(Failure(round(t, 4), "planning", new_target,
                                     f"no path to any OOP ({self.plans[-1].status})"))
        self._sub, self.goal_heading = None, None
        return np.array([pose[:2], pose[:2]])

    def _remaining(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        """The current sub-path from the point nearest the robot on, starting at the robot."""
        sub = self._sub
        assert sub is not None
        seg = np.diff(sub, axis=0)
        ap = xy[None, :] - sub[:-1]
        den = np.maximum(np.einsum("ij,ij->i", seg, seg), 1e-12)
        u = np.clip(np.einsum("ij,ij->i", ap, seg) / den, 0.0, 1.0)
        d = np.hypot(*(sub[:-1] + u[:, None] * seg - xy).T)
        i = int(np.argmin(d))
        return np.vstack([xy, sub[i + 1:]])
