"""Episodes among a recorded crowd: sampled robot tasks, run with a planner, scored.

A task (:class:`Task`) is a start and a goal on opposite sides of the recording's area at a
recording time ``t0`` when people are present. An episode (:func:`run_episode`) drives the
robot from the start with the project's own parts:

1. every ``replan_period`` seconds, a perception step on the people present
   (:meth:`~ompl_social.scene.crowd.Recording.scenario_at`, then
   :func:`~ompl_social.scene.analysis.analyse_scene`), a planning scene
   (:meth:`~ompl_social.planning.PlanningScene.from_analysis`, goal: the task's point) and
   a query (:func:`~ompl_social.planning.plan_path`) with the chosen planner;
2. every ``dt`` seconds, the path tracker shared with the cruise and the MAVLink bridge
   (:func:`~ompl_social.cruising.pursuit.pure_pursuit`,
   :class:`~ompl_social.cruising.pursuit.SetpointShaper`,
   :func:`~ompl_social.cruising.pursuit.unicycle_step`).

The recorded people **do not react** to the robot: they walk where they walked. A query
that fails (the robot's start inside someone's personal disc or a gaze space, a goal
momentarily covered, no path in the budget) keeps the previous path, or waits when there is
none; the failures are counted. Group-aware planners (VMD-RRT*) plan with every group's gaze
space forbidden; the others (path-length RRT*, the Gaussian baseline) do not perceive groups:
their free space keeps only the personal discs. Everyone is scored on the same perceived
groups (:mod:`ompl_social.experiments.metrics`).

Episodes are independent jobs: :func:`run_jobs` runs them in one process, in
``workers`` processes (``concurrent.futures``), or on a Ray cluster (``ray_address``; Ray
is imported only then).
"""

from __future__ import annotations

import dataclasses
import gc
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ompl_social.arrays import FloatArray
from ompl_social.errors import DataError, OmplSocialError, PlanningError
from ompl_social.experiments.metrics import (
    METRIC_NAMES,
    EpisodeTrace,
    GroupView,
    episode_metrics,
)
from ompl_social.model.geometry import Obstacle, obstacle_clearance
from ompl_social.model.params import SocialParams
from ompl_social.scene.crowd import Recording
from ompl_social.scene.scenario import Robot

__all__ = ["Task", "EpisodeConfig", "Episode", "sample_tasks", "run_episode", "Job",
           "run_jobs", "EPISODE_COLUMNS", "STEP_COLUMNS"]


@dataclass(frozen=True)
class Task:
    """A robot task: cross from ``start`` to ``goal`` starting at recording time ``t0``."""

    index: int
    t0: float
    start: tuple[float, float]
    goal: tuple[float, float]
    kind: str = "cross"


@dataclass(frozen=True, kw_only=True)
class EpisodeConfig:
    """How episodes run.

    Parameters
    ----------
    dt : float
        Control and recording step (s).
    replan_period : float
        Seconds between perception + planning steps.
    plan_iterations : int
        Iteration budget of each query (reproducible across machines).
    plan_time : float
        Wall-clock cap of each query (s).
    max_speed : float
        Robot speed limit (m/s).
    goal_tolerance : float
        Arrival radius (m).
    time_factor, time_slack : float
        Time limit = ``time_factor * distance / max_speed + time_slack`` (s).
    robot_radius, person_radius : float
        Disc radii (m) of the collision test.
    clearance : float
        A sampled start or goal keeps this far (m) from everyone at ``t0``.
    group_spaces : bool, optional
        Forbid gaze spaces in planning; None: only for the VMD planners.
    params : SocialParams
    """

    dt: float = 0.2
    replan_period: float = 1.0
    plan_iterations: int = 1500
    plan_time: float = 2.0
    max_speed: float = 1.0
    goal_tolerance: float = 0.3
    time_factor: float = 2.0
    time_slack: float = 10.0
    robot_radius: float = 0.25
    person_radius: float = 0.25
    clearance: float = 1.5
    group_spaces: bool | None = None
    params: SocialParams = field(default_factory=SocialParams)

    def __post_init__(self) -> None:
        for name in ("dt", "replan_period", "plan_time", "max_speed", "goal_tolerance",
                     "time_factor", "robot_radius", "person_radius"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise OmplSocialError(f"episode {name} must be a positive number, got {v!r}")
        if not (isinstance(self.plan_iterations, int) and self.plan_iterations > 0):
            raise OmplSocialError(f"episode plan_iterations must be a positive integer, got "
                                  f"{self.plan_iterations!r}")

    def time_limit(self, task: Task) -> float:
        return self.time_factor * math.dist(task.start, task.goal) / self.max_speed \
            + self.time_slack


# ---- tasks -----------------------------------------------------------------------------


def _side_point(rng: np.random.Generator, box: tuple[float, float, float, float], side: int,
                inset: float) -> tuple[float, float]:
    """A random point ``inset`` inside side 0 (left), 1 (right), 2 (bottom) or 3 (top)."""
    xmin, ymin, xmax, ymax = box
    if side in (0, 1):
        x = xmin + inset if side == 0 else xmax - inset
        return (x, float(rng.uniform(ymin + 2 * inset, ymax - 2 * inset)))
    y = ymin + inset if side == 2 else ymax - inset
    return (float(rng.uniform(xmin + 2 * inset, xmax - 2 * inset)), y)


def sample_tasks(rec: Recording, n: int, seed: int = 0, cfg: EpisodeConfig | None = None,
                 *, min_people: int = 1, inset: float = 1.0, tries: int = 500,
                 window: tuple[float, float] | None = None,
                 obstacles: Sequence[Obstacle] = ()) -> list[Task]:
    """``n`` crossing tasks: start and goal on opposite sides of the area, at a time when
    at least ``min_people`` are present and nobody is within ``cfg.clearance`` of either.

    ``window`` (s) bounds the start times; start and goal keep the robot's disc clear of
    the ``obstacles``' reactive boundaries.

    Raises
    ------
    DataError
        No such task found in ``tries`` draws (an empty or tiny recording).
    """
    cfg = cfg or EpisodeConfig()
    if not (isinstance(n, int) and n >= 1):
        raise OmplSocialError(f"the number of episodes must be an integer >= 1, got {n!r}")
    box = rec.bounds
    if min(box[2] - box[0], box[3] - box[1]) < 6 * inset:
        raise DataError(f"{rec.source}: the recorded area {box} is too small for crossing "
                        f"tasks (needs {6 * inset:g} m a side)")
    first, last = window if window is not None else (0.0, rec.duration)
    rng = np.random.default_rng(seed)
    tasks: list[Task] = []
    for _ in range(tries * n):
        side = int(rng.integers(4))
        start = _side_point(rng, box, side, inset)
        goal = _side_point(rng, box, side ^ 1, inset)
        if obstacles and float(np.min(obstacle_clearance([start, goal], tuple(obstacles)))) \
                < cfg.robot_radius:
            continue
        probe = Task(len(tasks), 0.0, start, goal)
        latest = last - 0.5 * cfg.time_limit(probe)
        if latest <= first:
            continue
        t0 = float(np.round(rng.uniform(first, latest) / cfg.dt) * cfg.dt)
        _, poses, _ = rec.state(t0)
        if len(poses) < min_people:
            continue
        if len(poses) and min(np.min(np.hypot(*(poses[:, :2] - np.array(p)).T))
                              for p in (start, goal)) < cfg.clearance:
            continue
        tasks.append(Task(len(tasks), t0, start, goal))
        if len(tasks) == n:
            return tasks
    raise DataError(f"{rec.source}: found only {len(tasks)} of {n} tasks with people present "
                    f"and a free start and goal in {tries * n} draws")


# ---- one episode -----------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Episode:
    """One episode's outcome: the ``episodes.csv`` row, the step rows and the trace."""

    row: dict[str, Any]
    steps: list[dict[str, Any]]
    trace: EpisodeTrace
    paths: tuple[FloatArray, ...] = ()


def _groups_of(an: Any, columns: dict[str, int], ids: Sequence[str]) -> list[
        tuple[tuple[int, ...], tuple[float, float, float] | None]]:
    """(member columns, gaze disc) of every perceived group of two or more."""
    gaze = {g.group: (float(g.centre[0]), float(g.centre[1]), float(g.radius))
            for g in an.gaze_spaces}
    out = []
    for k in range(an.n_groups):
        members = an.members(k)
        if len(members) >= 2:
            out.append((tuple(columns[ids[i]] for i in members), gaze.get(k)))
    return out


def _views(groups: Sequence[tuple[tuple[int, ...], tuple[float, float, float] | None]],
           people: FloatArray) -> tuple[GroupView, ...]:
    """Group views at one step: o-spaces from the members' current positions."""
    views = []
    for members, gaze in groups:
        pts = people[list(members)]
        pts = pts[~np.isnan(pts[:, 0])]
        if len(pts) < 2:
            continue
        c = pts.mean(axis=0)
        r = float(np.mean(np.hypot(*(pts - c).T)))
        views.append(GroupView(members, (float(c[0]), float(c[1]), r), gaze))
    return tuple(views)


def _plan(rec: Recording, t: float, pose: tuple[float, float, float], task: Task,
          planner: str, seed: int, cfg: EpisodeConfig, aware: bool,
          obstacles: Sequence[Obstacle]) -> tuple[Any, FloatArray | None, str]:
    """One perception + planning step: (analysis, path or None, status text)."""
    from ompl_social.planning import PlanningScene, plan_path
    from ompl_social.scene.analysis import analyse_scene

    robot = Robot(pose[0], pose[1], pose[2], cfg.robot_radius)
    sc = rec.scenario_at(t, robot=robot, obstacles=obstacles, params=cfg.params)
    an = analyse_scene(sc, robot=np.array(pose))
    scene = PlanningScene.from_analysis(an if aware else dataclasses.replace(an, gaze_spaces=()))
    try:
        res = plan_path(scene, pose[:2], task.goal, planner=planner, seed=seed,
                        time=cfg.plan_time, iterations=cfg.plan_iterations)
    except PlanningError as exc:
        status = getattr(exc, "status", None)
        return an, None, str(status) if status is not None else "error"
    return an, res.path, str(res.status)


def run_episode(rec: Recording, task: Task, planner: str = "VMDRRTstar", seed: int = 0,
                cfg: EpisodeConfig | None = None, obstacles: Sequence[Obstacle] = (),
                keep_paths: bool = False) -> Episode:
    """Run one episode (module docstring) and score it."""
    from ompl_social.cruising.pursuit import (
        STOP,
        PursuitConfig,
        SetpointShaper,
        pure_pursuit,
        unicycle_step,
    )
    from ompl_social.planning import VMD_PLANNERS, resolve_planner_name

    cfg = cfg or EpisodeConfig()
    name = resolve_planner_name(planner)
    aware = cfg.group_spaces if cfg.group_spaces is not None else name in VMD_PLANNERS
    tcfg = PursuitConfig(max_speed=cfg.max_speed)
    shaper = SetpointShaper(tcfg)
    limit = cfg.time_limit(task)
    n_steps = int(math.ceil(limit / cfg.dt)) + 1
    window = [tr for tr in rec.tracks if tr.end >= task.t0 and tr.start <= task.t0 + limit]
    columns = {tr.id: j for j, tr in enumerate(window)}
    heading = math.atan2(task.goal[1] - task.start[1], task.goal[0] - task.start[0])
    pose = (task.start[0], task.start[1], heading)
    path: FloatArray | None = None
    groups: list[tuple[tuple[int, ...], tuple[float, float, float] | None]] = []
    log = _Log(n_steps, len(window))
    next_plan, replans, failures, paths = 0.0, 0, 0, []
    for k in range(n_steps):
        t = task.t0 + k * cfg.dt
        log.people_at(k, rec, t, columns)
        status = ""
        if k * cfg.dt >= next_plan - 1e-9:
            an, new, status = _plan(rec, t, pose, task, name, seed * 100003 + replans, cfg,
                                    aware, obstacles)
            groups = _groups_of(an, columns, an.scenario.ids)
            replans += 1
            next_plan += cfg.replan_period
            if new is None:
                failures += 1
            else:
                path = new
                if keep_paths:
                    paths.append(new)
        log.robot_at(k, pose, _views(groups, log.people[k]), status)
        if math.dist(pose[:2], task.goal) <= cfg.goal_tolerance:
            break
        sp = pure_pursuit(path, pose, tcfg) if path is not None else STOP
        sp = shaper.shape(sp, cfg.dt)
        pose = unicycle_step(pose, sp, cfg.dt)
    trace = log.trace(task, cfg, limit)
    metrics = episode_metrics(trace)
    outcome = ("success" if metrics["success"] else "collision" if metrics["collision"]
               else "timeout")
    row: dict[str, Any] = {
        "recording": rec.name, "planner": name, "seed": seed, "task": task.index,
        "kind": task.kind, "t0": task.t0, "start_x": task.start[0], "start_y": task.start[1],
        "goal_x": task.goal[0], "goal_y": task.goal[1], "outcome": outcome, **metrics,
        "replans": replans, "plan_failures": failures, "steps": len(trace.t),
        "group_aware": int(aware)}
    return Episode(row, log.step_rows(row, trace), trace, tuple(paths))


class _Log:
    """Per-step arrays of one episode."""

    def __init__(self, n: int, n_people: int) -> None:
        self.n = 0
        self.robot = np.zeros((n, 3))
        self.people = np.full((n, n_people, 2), np.nan)
        self.people_v = np.full((n, n_people, 2), np.nan)
        self.groups: list[tuple[GroupView, ...]] = []
        self.status: list[str] = []

    def people_at(self, k: int, rec: Recording, t: float, columns: dict[str, int]) -> None:
        ids, poses, vel = rec.state(t)
        for pid, p, v in zip(ids, poses, vel, strict=True):
            j = columns.get(pid)
            if j is not None:
                self.people[k, j] = p[:2]
                self.people_v[k, j] = v

    def robot_at(self, k: int, pose: tuple[float, float, float],
                 views: tuple[GroupView, ...], status: str) -> None:
        self.robot[k] = pose
        self.groups.append(views)
        self.status.append(status)
        self.n = k + 1

    def trace(self, task: Task, cfg: EpisodeConfig, limit: float) -> EpisodeTrace:
        n = self.n
        return EpisodeTrace(t=task.t0 + cfg.dt * np.arange(n, dtype=float),
                            robot=self.robot[:n].copy(), people=self.people[:n].copy(),
                            people_v=self.people_v[:n].copy(), start=task.start,
                            goal=task.goal, goal_tolerance=cfg.goal_tolerance,
                            time_limit=limit, groups=tuple(self.groups[:n]),
                            robot_radius=cfg.robot_radius, person_radius=cfg.person_radius)

    def step_rows(self, row: dict[str, Any], tr: EpisodeTrace) -> list[dict[str, Any]]:
        from ompl_social.experiments.metrics import nearest_distances

        d = nearest_distances(tr)
        present = np.sum(~np.isnan(tr.people[:, :, 0]), axis=1)
        rows = []
        for k in range(len(tr.t)):
            x, y = float(tr.robot[k, 0]), float(tr.robot[k, 1])
            rows.append({
                "recording": row["recording"], "planner": row["planner"],
                "seed": row["seed"], "task": row["task"], "step": k,
                "t": round(float(tr.t[k]), 6), "x": x, "y": y,
                "heading": float(tr.robot[k, 2]), "people": int(present[k]),
                "nearest": float(d[k]), "groups": len(tr.groups[k]),
                "in_o_space": int(any(math.hypot(x - g.o_space[0], y - g.o_space[1])
                                      < g.o_space[2] for g in tr.groups[k])),
                "in_gaze_space": int(any(g.gaze is not None and math.hypot(
                    x - g.gaze[0], y - g.gaze[1]) < g.gaze[2] for g in tr.groups[k])),
                "plan": self.status[k]})
        return rows


#: Columns of ``episodes.csv`` and ``steps.csv``, in order.
EPISODE_COLUMNS = ("recording", "planner", "seed", "task", "kind", "t0", "start_x",
                   "start_y", "goal_x", "goal_y", "outcome", *METRIC_NAMES, "replans",
                   "plan_failures", "steps", "group_aware")
STEP_COLUMNS = ("recording", "planner", "seed", "task", "step", "t", "x", "y", "heading",
                "people", "nearest", "groups", "in_o_space", "in_gaze_space", "plan")


# ---- many episodes ---------------------------------------------------------------------


@dataclass(frozen=True)
class Job:
    """One episode to run: a task, a planner and a seed."""

    task: Task
    planner: str
    seed: int


_WORKER: dict[str, Any] = {}


def _init_worker(rec: Recording, cfg: EpisodeConfig, obstacles: tuple[Obstacle, ...]) -> None:
    _WORKER.update(rec=rec, cfg=cfg, obstacles=obstacles)


def _run_job(job: Job, rec: Recording | None = None, cfg: EpisodeConfig | None = None,
             obstacles: tuple[Obstacle, ...] | None = None) -> tuple[dict[str, Any],
                                                                    list[dict[str, Any]]]:
    ep = run_episode(rec or _WORKER["rec"], job.task, job.planner, job.seed,
                     cfg or _WORKER["cfg"],
                     obstacles if obstacles is not None else _WORKER["obstacles"])
    out = (ep.row, ep.steps)
    del ep
    gc.collect()  # OMPL objects held by reference cycles go now, not at exit
    return out


def run_jobs(rec: Recording, jobs: Sequence[Job], cfg: EpisodeConfig | None = None, *,
             obstacles: Sequence[Obstacle] = (), workers: int = 1,
             ray_address: str | None = None,
             progress: Callable[[int, int], None] | None = None
             ) -> list[tuple[dict[str, Any], list[dict[str, Any]]]]:
    """Run ``jobs``; results (episode row, step rows) in the order of ``jobs``.

    ``workers`` > 1 runs them in that many processes; ``ray_address`` (e.g. ``"auto"``,
    ``"local"`` or ``"ray://head:10001"``) on Ray instead, one task per episode.
    """
    cfg = cfg or EpisodeConfig()
    obs = tuple(obstacles)
    if not (isinstance(workers, int) and workers >= 1):
        raise OmplSocialError(f"--workers must be an integer >= 1, got {workers!r}")
    if ray_address is not None:
        return _run_ray(rec, jobs, cfg, obs, ray_address, progress)
    total = len(jobs)
    if workers == 1 or total <= 1:
        out = []
        for i, job in enumerate(jobs):
            out.append(_run_job(job, rec, cfg, obs))
            if progress:
                progress(i + 1, total)
        return out
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = mp.get_context("spawn")  # fresh interpreters: no OMPL state copied by fork
    res: list[Any] = [None] * total
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                             initargs=(rec, cfg, obs)) as ex:
        futs = {ex.submit(_run_job, job): i for i, job in enumerate(jobs)}
        for done, fut in enumerate(as_completed(futs), 1):
            res[futs[fut]] = fut.result()
            if progress:
                progress(done, total)
    return res


def _run_ray(rec: Recording, jobs: Sequence[Job], cfg: EpisodeConfig,
             obs: tuple[Obstacle, ...], address: str,
             progress: Callable[[int, int], None] | None) -> list[Any]:
    """The same jobs as Ray tasks; the recording is put in the object store once."""
    try:
        import ray  # type: ignore[import-not-found, unused-ignore]
    except ImportError:
        raise OmplSocialError("--ray needs the 'ray' package (pip install ray)") from None
    started = not ray.is_initialized()
    if started:
        ray.init(address=None if address == "local" else address, include_dashboard=False,
                 log_to_driver=False, configure_logging=False)
    try:
        remote = ray.remote(_run_shared)
        shared = ray.put((rec, cfg, obs))  # an ObjectRef argument arrives as its value
        refs = [remote.remote(job, shared) for job in jobs]
        out: list[Any] = [None] * len(refs)
        pending = {r: i for i, r in enumerate(refs)}
        done = 0
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for r in ready:
                out[pending.pop(r)] = ray.get(r)
                done += 1
                if progress:
                    progress(done, len(refs))
        return out
    finally:
        if started:
            ray.shutdown()


def _run_shared(job: Job, shared: tuple[Recording, EpisodeConfig, tuple[Obstacle, ...]]
                ) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    rec, cfg, obs = shared
    return _run_job(job, rec, cfg, obs)
