"""Optimal observation positions (OOPs), social damping and social gaze spaces.

References
----------
Mu et al., Section II.B.2, eqs 13-19, and eq 25 (arrive rate). Choices the paper leaves
open (docs/design.md, "Observation positions" and "Gaze spaces"):

* eq 13 is solved as a 2-D root problem from many starting points around the group; every
  distinct root that is admissible (outside personal spaces, outside the obstacles'
  reactive boundaries, inside the map, not inside another group's gaze space) is kept and
  the candidates are ranked by distance from the robot;
* the angles of eq 15 are averaged as a circular mean;
* the gaze radius is the norm |gamma_k - O_k| (the paper prints a square, which is not a
  length);
* the required robot heading is the direction from the OOP towards the group: eq 15's
  angle Arg(xi_k). Because beta < 0, the damping vector itself points the other way
  (away from the group), so this is also "the direction of xi_k plus pi" of eq 25.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import root

from ompl_social.model.geometry import obstacle_clearance
from ompl_social.model.params import SocialParams
from ompl_social.model.proxemics import ProxemicsField

if TYPE_CHECKING:
    from ompl_social.scene.scenario import Scenario

__all__ = [
    "OOP",
    "observation_positions",
    "gaze_points",
    "gaze_centre",
    "damping",
    "oop_residual",
    "arrive_rate",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class OOP:
    """One candidate observation position of a group.

    Attributes
    ----------
    group : int
        Group label.
    members : tuple of int
        Indices of the group's members in the pose array.
    position : ndarray of shape (2,)
        O_k, metres.
    heading : float
        Required robot heading at O_k (rad), facing the group.
    gaze_centre : ndarray of shape (2,)
        gamma_k of eq 19.
    gaze_radius : float
        R_k = |gamma_k - O_k|.
    residual : float
        |V_gk(O_k) + xi_k(O_k)|, ~0 for a root of eq 13.
    xi : ndarray of shape (2,)
        The social damping vector at O_k (eqs 14-16).
    """

    group: int
    members: tuple[int, ...]
    position: FloatArray
    heading: float
    gaze_centre: FloatArray
    gaze_radius: float
    residual: float
    xi: FloatArray

    def __repr__(self) -> str:
        x, y = self.position
        return (f"OOP(group={self.group}, position=({x:.3f}, {y:.3f}), "
                f"heading={self.heading:.3f}, gaze_radius={self.gaze_radius:.3f}, "
                f"residual={self.residual:.2e})")


def gaze_points(poses: ArrayLike, params: SocialParams | None = None) -> FloatArray:
    """Gaze point of each person, eqs 17-18: ``p_j + r (cos th_j, sin th_j)``, shape (n, 2).

    Examples
    --------
    >>> gaze_points([[1.0, 2.0, 0.0]]).tolist()  # r = 0.05 m ahead (Table I)
    [[1.05, 2.0]]
    """
    params = params or SocialParams()
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    return p[:, :2] + params.gaze_r * np.stack([np.cos(p[:, 2]), np.sin(p[:, 2])], axis=1)


def gaze_centre(poses: ArrayLike, params: SocialParams | None = None) -> FloatArray:
    """Group gaze centre gamma_k, eq 19: the mean of the members' gaze points, shape (2,)."""
    centre: FloatArray = gaze_points(poses, params).mean(axis=0)
    return centre


def _xi_angle(o: FloatArray, members_xy: FloatArray) -> float:
    """Eqs 15-16: circular mean of the angles from each member to O, plus pi."""
    d = o[None, :] - members_xy
    theta = np.arctan2(d[:, 1], d[:, 0])
    return float(np.arctan2(np.sin(theta).sum(), np.cos(theta).sum()) + np.pi)


def damping(o: ArrayLike, members_xy: ArrayLike, params: SocialParams | None = None) -> FloatArray:
    """Social damping xi_k at point ``o`` for a group at ``members_xy`` (n, 2), eqs 14-16.

    ``xi = Amp (cos Arg, sin Arg)`` with ``Amp = beta e^-n / n`` (eq 14, signed: with
    beta < 0 the vector points away from the group) and ``Arg`` from eqs 15-16.
    """
    params = params or SocialParams()
    xy = np.asarray(members_xy, dtype=float).reshape(-1, 2)
    n = len(xy)
    amp = params.beta * np.exp(-n) / n
    ang = _xi_angle(np.asarray(o, dtype=float), xy)
    xi: FloatArray = amp * np.array([np.cos(ang), np.sin(ang)])
    return xi


def oop_residual(
    o: ArrayLike, poses: ArrayLike, params: SocialParams | None = None
) -> FloatArray:
    """Eq 13's left side ``V_gk(O) + xi_k(O)`` for the group with member poses (n, 3)."""
    params = params or SocialParams()
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    o = np.asarray(o, dtype=float)
    field = ProxemicsField(p, params)
    return field.at(o) + damping(o, p[:, :2], params)


def arrive_rate(robot_pose: ArrayLike, oop: OOP) -> float:
    """Arrive rate A_r of eq 25.

    ``A_r = exp(-((x_r - O_x)^2 + (y_r - O_y)^2 + sin^2(theta_r - heading)))`` where
    ``heading`` is the required heading at the OOP (eq 25's Arg(xi_k) + pi).

    Examples
    --------
    >>> import numpy as np
    >>> o = OOP(0, (0,), np.array([1.0, 0.0]), np.pi, np.zeros(2), 1.0, 0.0, np.zeros(2))
    >>> arrive_rate([1.0, 0.0, np.pi], o)
    1.0
    """
    x, y, th = (float(v) for v in np.asarray(robot_pose, dtype=float)[:3])
    dx = x - oop.position[0]
    dy = y - oop.position[1]
    return float(np.exp(-(dx * dx + dy * dy + np.sin(th - oop.heading) ** 2)))


def _start_points(poses: FloatArray, params: SocialParams) -> FloatArray:
    """Starting points for the root search: rings around the group centroid."""
    xy = poses[:, :2]
    c = xy.mean(axis=0)
    spread = float(np.max(np.hypot(*(xy - c).T))) if len(xy) > 1 else 0.0
    base = max(params.personal_radius, 4.0 * params.length_scale)
    radii = spread + base * np.array([0.6, 1.0, 1.5, 2.2, 3.2])
    ang = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
    rr, aa = np.meshgrid(radii, ang)
    ring: FloatArray = c + np.stack([rr.ravel() * np.cos(aa.ravel()),
                                     rr.ravel() * np.sin(aa.ravel())], 1)
    return ring


def _residuals(field: ProxemicsField, xy: FloatArray, params: SocialParams,
               o: FloatArray) -> FloatArray:
    """Eq 13's left side at many points ``o`` (m, 2) at once: shape (m, 2)."""
    n = len(xy)
    amp = params.beta * np.exp(-n) / n
    d = o[:, None, :] - xy[None, :, :]  # (m, n, 2)
    theta = np.arctan2(d[..., 1], d[..., 0])
    ang = np.arctan2(np.sin(theta).sum(axis=1), np.cos(theta).sum(axis=1)) + np.pi
    res: FloatArray = field.at(o) + amp * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return res


def _group_roots(poses: FloatArray, params: SocialParams) -> list[tuple[FloatArray, float]]:
    """Distinct roots of eq 13 for one group, with their residual norms.

    All starting points are advanced together by a damped Newton iteration (vectorised,
    central-difference Jacobian); the distinct points it converges to are then polished
    one by one with MINPACK's hybrid method (scipy.optimize.root).
    """
    field = ProxemicsField(poses, params)
    xy = poses[:, :2]
    n = len(poses)
    amp = abs(params.beta * np.exp(-n) / n)

    def fun_many(o: FloatArray) -> FloatArray:
        return _residuals(field, xy, params, o)

    def fun(o: FloatArray) -> FloatArray:
        one: FloatArray = fun_many(o[None, :])[0]
        return one

    o = _start_points(poses, params)
    h = 1e-5 * max(params.length_scale, 0.05)
    max_step = 0.5 * max(params.length_scale, 0.05) * 4
    for _ in range(40):
        f = fun_many(o)
        jx = (fun_many(o + [h, 0.0]) - fun_many(o - [h, 0.0])) / (2 * h)
        jy = (fun_many(o + [0.0, h]) - fun_many(o - [0.0, h])) / (2 * h)
        det = jx[:, 0] * jy[:, 1] - jy[:, 0] * jx[:, 1]
        ok = np.abs(det) > 1e-300
        det = np.where(ok, det, 1.0)
        # Newton step -J^-1 f for the 2x2 Jacobian [jx jy]
        sx = -(jy[:, 1] * f[:, 0] - jy[:, 0] * f[:, 1]) / det
        sy = -(-jx[:, 1] * f[:, 0] + jx[:, 0] * f[:, 1]) / det
        step = np.where(ok[:, None], np.stack([sx, sy], axis=1), 0.0)
        norm = np.hypot(step[:, 0], step[:, 1])
        step *= np.minimum(1.0, max_step / np.maximum(norm, 1e-300))[:, None]
        o = o + step
        if np.all(norm < 1e-10):
            break
    f = np.hypot(*fun_many(o).T)
    tol = 1e-6 * amp
    dedup = 1e-3 * max(params.length_scale, 0.05)
    roots: list[tuple[FloatArray, float]] = []
    order = np.argsort(f)
    for i in order:
        if not np.all(np.isfinite(o[i])) or f[i] > 1e-2 * amp:
            continue
        if any(np.linalg.norm(o[i] - r) < 10 * dedup for r, _ in roots):
            continue
        sol = root(fun, o[i], method="hybr", options={"xtol": 1e-12})
        x = sol.x
        res = float(np.linalg.norm(fun(x)))
        if not np.all(np.isfinite(x)) or res > tol:
            continue
        # inside the clipped personal disc the field is not the model's; no root there
        if np.min(np.hypot(*(xy - x).T)) <= params.personal_radius:
            continue
        if any(np.linalg.norm(x - r) < dedup for r, _ in roots):
            continue
        roots.append((x, res))
    return roots


def observation_positions(
    poses: ArrayLike,
    labels: ArrayLike,
    params: SocialParams | None = None,
    robot: ArrayLike | None = None,
    scenario: Scenario | None = None,
) -> list[list[OOP]]:
    """Candidate OOPs of every group, ranked for the robot (eqs 13-19).

    Parameters
    ----------
    poses : array_like of shape (n, 3)
        All people (x, y, heading).
    labels : array_like of shape (n,)
        Group label of each person (e.g. from :func:`~ompl_social.cluster_groups`),
        labels 0..G-1.
    params : SocialParams, optional
        Defaults to ``scenario.params`` when a scenario is given.
    robot : array_like of shape (2,) or (3,), optional
        Robot position used to rank candidates (nearest first); defaults to the
        scenario's robot. Without either, candidates are ranked by distance to the group.
    scenario : Scenario, optional
        Supplies map bounds, obstacles and the robot radius for the admissibility filters.

    Returns
    -------
    list of list of OOP
        Entry ``k`` holds the admissible candidates of group ``k``, best first (possibly
        empty when the group has no admissible root).

    Notes
    -----
    A candidate is admissible when the robot's disc there is inside the map, outside every
    obstacle's reactive boundary, at least ``personal_radius`` from everyone, and not inside
    another group's gaze space (the disc of centre gamma_j and radius R_j of that group's
    best candidate). Because gaze spaces depend on the chosen OOPs, the filter is iterated:
    candidates are removed (never restored) until none lies in another group's gaze space,
    removing first from groups that have alternatives.
    """
    if params is None:
        params = scenario.params if scenario is not None else SocialParams()
    p = np.asarray(poses, dtype=float).reshape(-1, 3)
    lab = np.asarray(labels).astype(int).reshape(-1)
    if len(lab) != len(p):
        raise ValueError(f"labels has {len(lab)} entries for {len(p)} poses")
    if not np.all(np.isfinite(p)):
        bad = int(np.argwhere(~np.isfinite(p))[0, 0])
        raise ValueError(f"poses must be finite; row {bad} is {p[bad].tolist()}")
    if robot is None and scenario is not None:
        robot = scenario.robot_pose
    robot_xy = None if robot is None else np.asarray(robot, dtype=float)[:2]
    robot_r = scenario.robot.radius if scenario is not None else 0.0
    n_groups = int(lab.max()) + 1 if len(lab) else 0

    cands = [_group_candidates(k, np.flatnonzero(lab == k), p, params, scenario, robot_xy,
                               robot_r) for k in range(n_groups)]
    return _exclude_gaze_conflicts(cands, robot_r)


def _group_candidates(k: int, members: NDArray[np.intp], poses: FloatArray,
                      params: SocialParams, scenario: Scenario | None,
                      robot_xy: FloatArray | None, robot_r: float) -> list[OOP]:
    """Statically admissible OOPs of group ``k``, nearest to the robot (or group) first."""
    gp = poses[members]
    centre = gaze_centre(gp, params)
    found = []
    for o, res in _group_roots(gp, params):
        if not _static_admissible(o, poses, params, scenario, robot_r):
            continue
        xi = damping(o, gp[:, :2], params)
        heading = float(np.arctan2(-xi[1], -xi[0]))
        found.append(OOP(k, tuple(int(i) for i in members), o, heading, centre,
                         float(np.linalg.norm(centre - o)), res, xi))
    ref = robot_xy if robot_xy is not None else gp[:, :2].mean(axis=0)
    found.sort(key=lambda c: (float(np.linalg.norm(c.position - ref)), c.position.tolist()))
    return found


def _exclude_gaze_conflicts(cands: list[list[OOP]], robot_r: float) -> list[list[OOP]]:
    """Drop candidates inside another group's gaze space (that of its best candidate).

    Removal is monotone (a removed candidate never returns), so the loop ends; in a mutual
    conflict, candidates of groups that have alternatives go first, so a group does not
    lose its last OOP needlessly.
    """
    kept = cands
    while True:
        best = [c[0] if c else None for c in kept]
        bad = [[_inside_other_gaze(c, k, best, robot_r) for c in group]
               for k, group in enumerate(kept)]
        spare = [any(b) and len(g) > 1 for g, b in zip(kept, bad, strict=True)]
        if not any(any(b) for b in bad):
            break
        kept = [[c for c, is_bad in zip(g, b, strict=True)
                 if not (is_bad and (spare[k] or not any(spare)))]
                for k, (g, b) in enumerate(zip(kept, bad, strict=True))]
    return kept


def _inside_other_gaze(c: OOP, k: int, best: list[OOP | None], robot_r: float) -> bool:
    """Whether candidate ``c`` of group ``k`` puts the robot's disc in another gaze space."""
    return any(b is not None and j != k
               and float(np.linalg.norm(c.position - b.gaze_centre)) < b.gaze_radius + robot_r
               for j, b in enumerate(best))


def _static_admissible(o: FloatArray, poses: FloatArray, params: SocialParams,
                       scenario: Scenario | None, robot_r: float) -> bool:
    d = np.hypot(poses[:, 0] - o[0], poses[:, 1] - o[1])
    if np.any(d < params.personal_radius + robot_r):
        return False
    if scenario is not None:
        if not scenario.in_bounds(o[None, :], pad=robot_r)[0]:
            return False
        if scenario.obstacles and obstacle_clearance(o[None, :], scenario.obstacles)[0] < robot_r:
            return False
    return True
