"""Pose samples: the frame convention, validation rules and wire format of every source.

Every pose source (file replay, UDP JSON stream, motion capture) turns its raw samples into
:class:`PoseSample` through one :class:`FrameConvention` and one :class:`SampleValidator`
(:mod:`ompl_social.hardware.poses`), so frame handling and rejection rules are the same
everywhere.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ompl_social.arrays import wrap_angle

from .errors import BridgeError

__all__ = ["FrameConvention", "PoseSample", "PoseSnapshot", "SampleValidator", "RejectedSample",
           "number_field", "encode_frame"]

_AXES = {
    "enu": np.eye(3),
    "flu": np.eye(3),  # x forward, y left, z up: a z-up right-handed frame like ENU
    "ned": np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]),
    "yup": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),  # Motive default
}
_UP = {"enu": 2, "flu": 2, "ned": 2, "yup": 1}
_UNITS = {"m": 1.0, "mm": 1e-3}


@dataclass(frozen=True, kw_only=True)
class FrameConvention:
    """How a pose source's axes and units map to the world frame.

    Parameters
    ----------
    axes : {"enu", "flu", "ned", "yup"}
        The source's axes: z-up right-handed (``enu``, ``flu``), north-east-down
        (``ned``) or y-up right-handed with the ground in x-z (``yup``, OptiTrack
        Motive's default; world north is the source's -z).
    units : {"m", "mm"}
        Length unit of the source (Vicon and Qualisys stream millimetres).
    offset : tuple of float
        (x, y) of the source origin in the world frame, metres, added after rotation.
    yaw_offset : float
        Added to every heading, radians (a rigid body defined with its x axis not
        pointing forward).
    """

    axes: str = "enu"
    units: str = "m"
    offset: tuple[float, float] = (0.0, 0.0)
    yaw_offset: float = 0.0

    def __post_init__(self) -> None:
        if self.axes not in _AXES:
            raise BridgeError(f"frame axes {self.axes!r}: expected one of {sorted(_AXES)}")
        if self.units not in _UNITS:
            raise BridgeError(f"frame units {self.units!r}: expected 'm' or 'mm'")
        if len(self.offset) != 2 or not all(math.isfinite(v) for v in self.offset):
            raise BridgeError(f"frame offset {self.offset!r}: expected two finite numbers")
        if not math.isfinite(self.yaw_offset):
            raise BridgeError("frame yaw_offset must be finite")

    def to_world(
        self, position: Iterable[float], *, yaw: float | None = None,
        quaternion: Iterable[float] | None = None,
    ) -> tuple[float, float, float]:
        """Convert a source position plus yaw or quaternion to world ``(x, y, heading)``.

        Parameters
        ----------
        position : sequence of float
            (x, y) or (x, y, z) in source axes and units.
        yaw : float, optional
            Rotation about the source's up axis, radians.
        quaternion : sequence of float, optional
            Unit quaternion ``(w, x, y, z)`` of the body in source axes.

        Returns
        -------
        tuple of float
            World x, y (metres) and heading in (-pi, pi].
        """
        p = np.zeros(3)
        pos = np.asarray(list(position), dtype=float)
        if self.axes == "yup" and pos.size == 2:
            raise ValueError("a y-up source needs x, y and z")
        p[: pos.size] = pos
        m = _AXES[self.axes]
        world = m @ p * _UNITS[self.units]
        if quaternion is not None:
            w, qx, qy, qz = (float(v) for v in quaternion)
            norm = math.sqrt(w * w + qx * qx + qy * qy + qz * qz)
            if not norm > 1e-9:
                raise ValueError("zero quaternion")
            w, qx, qy, qz = w / norm, qx / norm, qy / norm, qz / norm
            # First column of the rotation matrix: the body x axis in source axes.
            fwd = np.array([
                1.0 - 2.0 * (qy * qy + qz * qz),
                2.0 * (qx * qy + w * qz),
                2.0 * (qx * qz - w * qy),
            ])
        elif yaw is not None:
            up = np.zeros(3)
            up[_UP[self.axes]] = 1.0
            ex = np.array([1.0, 0.0, 0.0])
            fwd = math.cos(yaw) * ex + math.sin(yaw) * np.cross(up, ex)
        else:
            raise ValueError("need yaw or quaternion")
        f = m @ fwd
        if math.hypot(f[0], f[1]) < 1e-6:
            raise ValueError("body x axis points straight up or down: heading undefined")
        heading = math.atan2(f[1], f[0]) + self.yaw_offset
        heading = wrap_angle(heading)
        return float(world[0] + self.offset[0]), float(world[1] + self.offset[1]), heading


@dataclass(frozen=True)
class PoseSample:
    """One validated planar pose.

    Attributes
    ----------
    t : float
        Sample time, wall-clock seconds (``time.time()`` base).
    name : str
        Body name.
    x, y : float
        World position, metres.
    heading : float
        World heading, radians in (-pi, pi].
    received : float
        Local ``time.monotonic()`` when the sample was accepted.
    """

    t: float
    name: str
    x: float
    y: float
    heading: float
    received: float


@dataclass(frozen=True)
class PoseSnapshot:
    """Latest poses at one instant: the robot's, the people's, and rejection counts."""

    robot: PoseSample | None
    people: dict[str, PoseSample]
    accepted: int
    rejected: dict[str, int]

    def robot_age(self, now: float | None = None) -> float:
        """Seconds since the robot pose was received (``inf`` if never)."""
        if self.robot is None:
            return math.inf
        return (time.monotonic() if now is None else now) - self.robot.received

    def people_array(self) -> np.ndarray:
        """People as an ndarray of shape (n, 3): x, y, heading (sorted by name)."""
        rows = [(p.x, p.y, p.heading) for _, p in sorted(self.people.items())]
        return np.array(rows, dtype=float).reshape(-1, 3)


@dataclass(frozen=True, kw_only=True)
class SampleValidator:
    """Rules a raw sample must pass to become a :class:`PoseSample`.

    Parameters
    ----------
    max_age : float or None
        Reject a sample whose ``t`` is older than this many seconds at receipt
        (sender and receiver share a wall clock); None disables the check.
    max_future : float
        Reject a sample stamped more than this many seconds in the future.
    max_abs : float
        Reject world coordinates beyond +-max_abs metres.
    max_speed : float
        Reject a body's sample that would mean moving faster than this (m/s) since its
        previous sample less than ``jump_window`` s before (a mocap mix-up or glitch); a
        body seen again after a longer gap is accepted wherever it is.
    jump_window : float
        See ``max_speed``, seconds.
    """

    max_age: float | None = 0.5
    max_future: float = 0.5
    max_abs: float = 1e4
    max_speed: float = 10.0
    jump_window: float = 1.0

    def __post_init__(self) -> None:
        if self.max_age is not None and not self.max_age > 0:
            raise BridgeError("max_age must be positive or None")
        if not (self.max_future >= 0 and self.max_abs > 0):
            raise BridgeError("max_future must be >= 0 and max_abs > 0")
        if not (self.max_speed > 0 and self.jump_window >= 0):
            raise BridgeError("max_speed must be > 0 and jump_window >= 0")


class RejectedSample(Exception):
    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def number_field(body: Mapping[str, Any], key: str) -> float:
    v = body.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise RejectedSample("malformed")
    try:
        f = float(v)
    except OverflowError:  # an integer of hundreds of digits
        raise RejectedSample("out_of_range") from None
    if not math.isfinite(f):
        raise RejectedSample("nan")
    return f


def encode_frame(t: float, bodies: Iterable[tuple[str, float, float, float]]) -> bytes:
    """Encode one wire-format frame (bodies as (name, x, y, yaw)); used by sim-vehicle."""
    return json.dumps({
        "t": t,
        "bodies": [{"name": n, "x": x, "y": y, "z": 0.0, "yaw": h} for n, x, y, h in bodies],
    }).encode()
