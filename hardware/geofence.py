"""Geofence for the bridge; the path tracker itself is shared with the simulation.

:mod:`ompl_social.cruising.pursuit` holds pure pursuit and setpoint shaping (import them
from there), so the simulated cruise runs what the robot runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ompl_social.cruising.pursuit import Setpoint

from .errors import BridgeError

__all__ = ["Geofence"]


@dataclass(frozen=True, kw_only=True)
class Geofence:
    """Axis-aligned fence from the map bounds, shrunk by a margin.

    Parameters
    ----------
    bounds : tuple of float
        (xmin, ymin, xmax, ymax) in the world frame, metres (a Scenario's ``.bounds``).
    margin : float
        Distance kept from the bounds, metres.
    horizon : float
        A setpoint is refused if holding it for this many seconds would leave the fence.
    """

    bounds: tuple[float, float, float, float]
    margin: float = 0.2
    horizon: float = 1.0

    def __post_init__(self) -> None:
        if len(self.bounds) != 4 or not all(math.isfinite(v) for v in self.bounds):
            raise BridgeError(f"geofence bounds {self.bounds!r}: expected 4 finite numbers")
        xmin, ymin, xmax, ymax = self.bounds
        if not (xmax - xmin > 2 * self.margin and ymax - ymin > 2 * self.margin):
            raise BridgeError(f"geofence bounds {self.bounds!r} leave no room inside a "
                              f"{self.margin:g} m margin")
        if not (self.margin >= 0 and self.horizon > 0):
            raise BridgeError("geofence margin must be >= 0 and horizon > 0")

    def contains(self, x: float, y: float) -> bool:
        xmin, ymin, xmax, ymax = self.bounds
        m = self.margin
        return xmin + m <= x <= xmax - m and ymin + m <= y <= ymax - m

    def allows(self, pose: tuple[float, float, float], sp: Setpoint) -> bool:
        """Whether ``sp`` keeps the robot inside over the horizon (stops always allowed).

        A robot already outside may only turn on the spot or stop.
        """
        if sp.forward == 0.0:
            return True
        x, y, th = pose
        if not self.contains(x, y):
            return False
        n = 10
        dt = self.horizon / n
        for _ in range(n):
            th += sp.yaw_rate * dt
            x += sp.forward * math.cos(th) * dt
            y += sp.forward * math.sin(th) * dt
            if not self.contains(x, y):
                return False
        return True
