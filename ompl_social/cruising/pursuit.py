"""Path tracking shared by every loop: pure pursuit, setpoint shaping, a unicycle base.

The simulated cruise (:func:`ompl_social.cruising.cruise` with ``pursuit=``), the MAVLink
bridge (:mod:`ompl_social.hardware.bridge`) and any other loop turn a sub-path into forward
speed and turn rate with the same :func:`pure_pursuit` and :class:`SetpointShaper`; the
simulation integrates them with :func:`unicycle_step`, as the emulated rover does.
Pure functions and small value objects; the loops own the timing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ompl_social.arrays import wrap_angle
from ompl_social.errors import OmplSocialError

__all__ = ["PursuitConfig", "PursuitError", "Setpoint", "STOP", "pure_pursuit",
           "SetpointShaper", "unicycle_step"]


class PursuitError(OmplSocialError, ValueError):
    """A tracker setting out of range."""


@dataclass(frozen=True, kw_only=True)
class PursuitConfig:
    """Tracker gains and the vehicle's limits.

    Parameters
    ----------
    lookahead : float
        Pure-pursuit look-ahead distance L, metres.
    max_speed : float
        Forward speed clamp, m/s (the rover never reverses).
    max_yaw_rate : float
        Turn-rate clamp, rad/s.
    max_accel : float
        Forward acceleration clamp, m/s^2 (braking to a safety stop is not limited).
    max_yaw_accel : float
        Turn-rate change clamp, rad/s^2.
    goal_tolerance : float
        Distance to the last waypoint counted as arrived, metres.
    turn_in_place : float
        Heading error beyond which the robot turns on the spot, radians.
    heading_gain : float
        Turn rate per radian of heading error when turning on the spot, 1/s.
    heading_tolerance : float
        At the goal, a final heading (when the planner gives one) counts as reached within
        this many radians.
    min_turn_radius : float
        Smallest turning radius of the base, metres; 0 (the default) for a differential
        base that turns on the spot. An Ackermann base (> 0) never turns on the spot: its
        turn rate is kept to |v| / min_turn_radius, a target behind it is approached on
        the tightest circle, and a final heading at the goal is not turned to.
    """

    lookahead: float = 0.6
    max_speed: float = 0.5
    max_yaw_rate: float = 1.0
    max_accel: float = 0.5
    max_yaw_accel: float = 3.0
    goal_tolerance: float = 0.15
    turn_in_place: float = math.radians(75.0)
    heading_gain: float = 1.5
    heading_tolerance: float = 0.1
    min_turn_radius: float = 0.0

    def __post_init__(self) -> None:
        r = self.min_turn_radius
        if not (isinstance(r, (int, float)) and math.isfinite(r) and r >= 0):
            raise PursuitError(f"tracker min_turn_radius must be a finite number >= 0, got "
                               f"{r!r}")
        for name in ("lookahead", "max_speed", "max_yaw_rate", "max_accel", "max_yaw_accel",
                     "goal_tolerance", "turn_in_place", "heading_gain", "heading_tolerance"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise PursuitError(f"tracker {name} must be a positive finite number, got {v!r}")


@dataclass(frozen=True)
class Setpoint:
    """Forward speed (m/s) and counter-clockwise turn rate (rad/s)."""

    forward: float
    yaw_rate: float

    @property
    def is_stop(self) -> bool:
        return self.forward == 0.0 and self.yaw_rate == 0.0


STOP = Setpoint(0.0, 0.0)


def pure_pursuit(path: NDArray[np.float64], pose: tuple[float, float, float],
                 cfg: PursuitConfig, final_heading: float | None = None) -> Setpoint:
    """Pure-pursuit command towards a polyline.

    Parameters
    ----------
    path : ndarray of shape (k, 2)
        Waypoints in the world frame, metres; the robot drives towards the last one.
    pose : tuple of float
        Robot (x, y, heading).
    cfg : PursuitConfig
        Gains and limits (speeds here are not yet rate-limited).
    final_heading : float, optional
        Heading (rad) to turn to in place once at the goal (an OOP's required heading).

    Returns
    -------
    Setpoint
        ``STOP`` at the goal (facing ``final_heading`` within ``heading_tolerance`` when
        given) or for an empty / non-finite path.
    """
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    x, y, th = pose
    if pts.shape[0] == 0 or not np.all(np.isfinite(pts)) or not all(
            math.isfinite(v) for v in pose):
        return STOP
    p = np.array([x, y])
    goal = pts[-1]
    dist_goal = float(np.hypot(*(goal - p)))
    if dist_goal <= cfg.goal_tolerance:
        if final_heading is None or not math.isfinite(final_heading) or cfg.min_turn_radius:
            return STOP
        err = wrap_angle(final_heading - th)
        if abs(err) <= cfg.heading_tolerance:
            return STOP
        return Setpoint(0.0, float(np.clip(cfg.heading_gain * err, -cfg.max_yaw_rate,
                                           cfg.max_yaw_rate)))
    # Closest point on the polyline, then walk forward by the look-ahead distance.
    if pts.shape[0] == 1:
        target = goal
    else:
        a, b = pts[:-1], pts[1:]
        d = b - a
        seg2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
        s = np.clip(np.einsum("ij,ij->i", p - a, d) / seg2, 0.0, 1.0)
        proj = a + s[:, None] * d
        i = int(np.argmin(np.hypot(*(proj - p).T)))
        remaining = cfg.lookahead
        cur = proj[i]
        target = goal
        for j in range(i, len(b)):
            seg = float(np.hypot(*(b[j] - cur)))
            if seg >= remaining:
                target = cur + (b[j] - cur) * (remaining / max(seg, 1e-12))
                break
            remaining -= seg
            cur = b[j]
    dx, dy = target - p
    alpha = math.atan2(dy, dx) - th
    alpha = wrap_angle(alpha)
    if cfg.min_turn_radius > 0:
        return _ackermann(alpha, math.hypot(dx, dy), dist_goal, cfg)
    if abs(alpha) > cfg.turn_in_place:
        return Setpoint(0.0, float(np.clip(cfg.heading_gain * alpha, -cfg.max_yaw_rate,
                                           cfg.max_yaw_rate)))
    ld = max(math.hypot(dx, dy), 1e-6)
    curvature = 2.0 * math.sin(alpha) / ld
    v = min(cfg.max_speed, dist_goal)  # slow down over the last metre
    if abs(curvature) * v > cfg.max_yaw_rate:
        v = cfg.max_yaw_rate / abs(curvature)
    return Setpoint(v, v * curvature)


def _ackermann(alpha: float, ld: float, dist_goal: float, cfg: PursuitConfig) -> Setpoint:
    """Pure pursuit for a base with a minimum turning radius: curvature clamped to
    1 / min_turn_radius, never a turn on the spot (a target behind is circled towards)."""
    k_max = 1.0 / cfg.min_turn_radius
    curvature = 2.0 * math.sin(alpha) / max(ld, 1e-6)
    if abs(alpha) > math.pi / 2:  # behind: the tightest turn towards it
        curvature = math.copysign(k_max, alpha)
    curvature = max(-k_max, min(k_max, curvature))
    v = min(cfg.max_speed, max(dist_goal, 0.1))
    if abs(curvature) * v > cfg.max_yaw_rate:
        v = cfg.max_yaw_rate / abs(curvature)
    return Setpoint(v, v * curvature)


class SetpointShaper:
    """Clamp speed, turn rate and their rates of change; never emit a non-finite value.

    Parameters
    ----------
    cfg : PursuitConfig
        Limits.
    """

    def __init__(self, cfg: PursuitConfig) -> None:
        self.cfg = cfg
        self.last = STOP

    def shape(self, sp: Setpoint, dt: float) -> Setpoint:
        """Limited version of ``sp`` after ``dt`` seconds since the previous one."""
        c = self.cfg
        if not (math.isfinite(sp.forward) and math.isfinite(sp.yaw_rate)) or not dt > 0:
            return self.stop()
        v = min(max(sp.forward, 0.0), c.max_speed)
        w = min(max(sp.yaw_rate, -c.max_yaw_rate), c.max_yaw_rate)
        dv, dw = c.max_accel * dt, c.max_yaw_accel * dt
        v = min(max(v, self.last.forward - dv), self.last.forward + dv)
        w = min(max(w, self.last.yaw_rate - dw), self.last.yaw_rate + dw)
        # rounding guard: stay inside the clamp after the rate limit
        v = min(max(v, 0.0), c.max_speed)
        w = min(max(w, -c.max_yaw_rate), c.max_yaw_rate)
        if c.min_turn_radius > 0:  # an Ackermann base cannot turn tighter than its radius
            w = min(max(w, -v / c.min_turn_radius), v / c.min_turn_radius)
        self.last = Setpoint(float(v), float(w))
        return self.last

    def stop(self) -> Setpoint:
        """An immediate stop (braking is not rate-limited)."""
        self.last = STOP
        return STOP


def unicycle_step(pose: tuple[float, float, float], sp: Setpoint, dt: float
                  ) -> tuple[float, float, float]:
    """Pose after holding ``sp`` for ``dt`` seconds (turn first, then drive: exact for
    straight motion and turning in place, first order otherwise).

    Examples
    --------
    >>> unicycle_step((0.0, 0.0, 0.0), Setpoint(0.5, 0.0), 2.0)
    (1.0, 0.0, 0.0)
    """
    x, y, th = pose
    th = wrap_angle(th + sp.yaw_rate * dt)
    return (x + sp.forward * math.cos(th) * dt, y + sp.forward * math.sin(th) * dt, th)
