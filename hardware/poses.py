"""Pose input: timestamped planar poses of the robot and of people in the world frame.

Every source (file replay, UDP JSON stream, motion capture through ``motioncapture``)
turns its raw samples into :class:`PoseSample` through one :class:`FrameConvention`
and one :class:`SampleValidator`, so frame handling and rejection rules are the same
everywhere. Rejected samples are counted per reason and never passed on.

World frame: the scenario's frame, x east, y north, heading in radians counter-clockwise
from +x, metres (ENU seen from above).

Wire format (UDP datagrams and JSON-lines replay files), one frame per datagram / line::

    {"t": 1718000000.25, "bodies": [
        {"name": "robot", "x": 1.0, "y": 2.0, "z": 0.0, "yaw": 0.5},
        {"name": "p1", "x": 3.0, "y": 1.0, "q": [1.0, 0.0, 0.0, 0.0]}]}

``t`` is wall-clock seconds (``time.time()`` of the sender); ``yaw`` is the rotation
about the source frame's up axis, ``q`` a unit quaternion ``[w, x, y, z]``; ``z`` is
optional. CSV replay files have the header ``t,name,x,y,yaw`` (optionally ``z``), one
body per row; their ``t`` is relative and replay starts at the first row.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import multiprocessing as mp
import queue
import threading
import time
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ompl_social.hardware.errors import BridgeError
from ompl_social.hardware.udp import bind_udp

__all__ = [
    "FrameConvention",
    "PoseSample",
    "PoseSnapshot",
    "SampleValidator",
    "PoseSource",
    "ReplayPoseSource",
    "UdpPoseSource",
    "MotionCapturePoseSource",
    "MOCAP_BACKENDS",
    "open_pose_source",
    "encode_frame",
]

log = logging.getLogger(__name__)

#: Backends of the ``motioncapture`` package (libmotioncapture).
MOCAP_BACKENDS = ("vicon", "optitrack", "optitrack_closed_source", "qualisys", "vrpn", "mock")

# Rows: world E, N, U expressed in the source axes.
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
        heading = math.atan2(math.sin(heading), math.cos(heading))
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
    """

    max_age: float | None = 0.5
    max_future: float = 0.5
    max_abs: float = 1e4

    def __post_init__(self) -> None:
        if self.max_age is not None and not self.max_age > 0:
            raise BridgeError("max_age must be positive or None")
        if not (self.max_future >= 0 and self.max_abs > 0):
            raise BridgeError("max_future must be >= 0 and max_abs > 0")


class _Reject(Exception):
    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def _number(body: Mapping[str, Any], key: str) -> float:
    v = body.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _Reject("malformed")
    if not math.isfinite(v):
        raise _Reject("nan")
    return float(v)


def encode_frame(t: float, bodies: Iterable[tuple[str, float, float, float]]) -> bytes:
    """Encode one wire-format frame (bodies as (name, x, y, yaw)); used by sim-vehicle."""
    return json.dumps({
        "t": t,
        "bodies": [{"name": n, "x": x, "y": y, "z": 0.0, "yaw": h} for n, x, y, h in bodies],
    }).encode()


class PoseSource:
    """Base of all pose sources: validation, latest-pose store, counters, lifetime.

    Subclasses feed raw frames to :meth:`_ingest_frame` from their own thread; the
    bridge reads :meth:`snapshot` from its loop. Use as a context manager or call
    :meth:`start` / :meth:`close`.

    Parameters
    ----------
    robot : str
        Name of the robot's body; every other body is a person.
    frame : FrameConvention
        Axes and units of the source.
    validator : SampleValidator
        Rejection rules.
    """

    def __init__(
        self, *, robot: str = "robot", frame: FrameConvention | None = None,
        validator: SampleValidator | None = None,
    ) -> None:
        self.robot_name = robot
        self.frame = frame or FrameConvention()
        self.validator = validator or SampleValidator()
        self._lock = threading.Lock()
        self._latest: dict[str, PoseSample] = {}
        self._rejected: Counter[str] = Counter()
        self._accepted = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: str | None = None

    # lifetime -------------------------------------------------------------------------
    def start(self) -> PoseSource:
        """Start the receiving thread; returns self."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._run_safe, name=type(self).__name__,
                                            daemon=True)
            self._thread.start()
        return self

    def close(self) -> None:
        """Stop receiving and release resources (idempotent)."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)

    def __enter__(self) -> PoseSource:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _run_safe(self) -> None:
        try:
            self._run()
        except Exception as exc:  # noqa: BLE001 - reported through .error and the watchdog
            self.error = f"{type(self).__name__}: {exc}"
            log.error("pose source stopped: %s", self.error)

    def _run(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    # ingestion ------------------------------------------------------------------------
    def _reject(self, reason: str, n: int = 1) -> None:
        with self._lock:
            self._rejected[reason] += n
        log.debug("rejected %d sample(s): %s", n, reason)

    def _ingest_bytes(self, data: bytes) -> None:
        try:
            frame = json.loads(data)
        except (ValueError, UnicodeDecodeError):
            self._reject("malformed")
            return
        self._ingest_frame(frame)

    def _ingest_frame(self, frame: Any, *, now_wall: float | None = None) -> None:
        """Validate one wire-format frame and store its accepted bodies."""
        if not isinstance(frame, dict) or not isinstance(frame.get("bodies"), list):
            self._reject("malformed")
            return
        try:
            t = _number(frame, "t")
        except _Reject as r:
            self._reject(r.reason, max(1, len(frame["bodies"])))
            return
        for body in frame["bodies"]:
            self._ingest_body(t, body, now_wall)

    def _ingest_body(self, t: float, body: Any, now_wall: float | None = None) -> None:
        try:
            sample = self._validate(t, body, time.time() if now_wall is None else now_wall)
        except _Reject as r:
            self._reject(r.reason)
            return
        with self._lock:
            prev = self._latest.get(sample.name)
            if prev is not None and sample.t <= prev.t:
                self._rejected["out_of_order"] += 1
                return
            self._latest[sample.name] = sample
            self._accepted += 1

    def _validate(self, t: float, body: Any, now_wall: float) -> PoseSample:
        if not isinstance(body, dict) or not isinstance(body.get("name"), str) \
                or not body["name"]:
            raise _Reject("malformed")
        v = self.validator
        if v.max_age is not None and now_wall - t > v.max_age:
            raise _Reject("stale")
        if t - now_wall > v.max_future:
            raise _Reject("future")
        x, y = _number(body, "x"), _number(body, "y")
        pos = [x, y, _number(body, "z")] if "z" in body else [x, y]
        try:
            if "q" in body:
                q = body["q"]
                if not isinstance(q, list) or len(q) != 4:
                    raise _Reject("malformed")
                quat = [_number({"v": c}, "v") for c in q]
                wx, wy, heading = self.frame.to_world(pos, quaternion=quat)
            else:
                wx, wy, heading = self.frame.to_world(pos, yaw=_number(body, "yaw"))
        except ValueError as exc:
            raise _Reject("malformed") from exc
        if not all(math.isfinite(c) for c in (wx, wy, heading)):
            raise _Reject("nan")
        if abs(wx) > v.max_abs or abs(wy) > v.max_abs:
            raise _Reject("out_of_range")
        return PoseSample(t, body["name"], wx, wy, heading, time.monotonic())

    # reading --------------------------------------------------------------------------
    def snapshot(self) -> PoseSnapshot:
        """The latest accepted pose of every body and the rejection counts."""
        with self._lock:
            robot = self._latest.get(self.robot_name)
            people = {k: s for k, s in self._latest.items() if k != self.robot_name}
            return PoseSnapshot(robot, people, self._accepted, dict(self._rejected))


class UdpPoseSource(PoseSource):
    """Wire-format JSON frames received as UDP datagrams.

    Parameters
    ----------
    host, port : str, int
        Local address to bind (port 0 picks a free one; read :attr:`port`).
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 0, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._sock = bind_udp(host, port, "mocap")
        self.port: int = self._sock.getsockname()[1]

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data = self._sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                break
            self._ingest_bytes(data)

    def close(self) -> None:
        super().close()
        self._sock.close()


class ReplayPoseSource(PoseSource):
    """Replay a CSV or JSON-lines file in real time, re-stamped to the current clock.

    Parameters
    ----------
    path : str or Path
        ``.csv`` (header ``t,name,x,y,yaw[,z]``) or ``.jsonl`` / ``.json`` (one
        wire-format frame per line; its ``t`` is taken relative to the first line).
    speed : float
        Replay speed factor.
    loop : bool
        Start again at the end.
    """

    def __init__(self, path: str | Path, *, speed: float = 1.0, loop: bool = False,
                 **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.path = Path(path)
        if not self.path.is_file():
            raise BridgeError(f"replay file {self.path}: no such file")
        if not speed > 0:
            raise BridgeError("replay speed must be positive")
        self.speed, self.loop = speed, loop
        self.finished = threading.Event()

    def _rows(self) -> list[tuple[float | None, Any]]:
        """(relative t or None if unreadable, frame) in file order."""
        rows: list[tuple[float | None, Any]] = []
        text = self.path.read_text(encoding="utf-8", errors="replace")
        if self.path.suffix.lower() == ".csv":
            reader = csv.DictReader(text.splitlines())
            missing = {"t", "name", "x", "y", "yaw"} - set(reader.fieldnames or ())
            if missing:
                raise BridgeError(f"replay file {self.path}: CSV header lacks {sorted(missing)}"
                                  " (expected t,name,x,y,yaw[,z])")
            for row in reader:
                body: dict[str, Any] = {"name": row.get("name")}
                try:
                    t: float | None = float(row["t"])
                    for k in ("x", "y", "yaw", "z"):
                        if row.get(k) not in (None, ""):
                            body[k] = float(row[k])
                except (TypeError, ValueError):
                    t, body = None, {}
                rows.append((t, {"t": t, "bodies": [body]}))
        else:
            for line in text.splitlines():
                if not line.strip():
                    continue
                try:
                    frame = json.loads(line)
                    t = float(frame["t"])
                except (ValueError, KeyError, TypeError):
                    frame, t = line, None
                rows.append((t, frame))
        return rows

    def _run(self) -> None:
        rows = self._rows()
        t_first = next((t for t, _ in rows if t is not None and math.isfinite(t)), 0.0)
        while not self._stop.is_set():
            start_wall = time.time()
            for t_rel, frame in rows:
                if t_rel is None or not math.isfinite(t_rel):
                    self._reject("malformed" if t_rel is None else "nan")
                    continue
                due = start_wall + (t_rel - t_first) / self.speed
                if self._stop.wait(max(0.0, due - time.time())):
                    return
                frame = dict(frame)
                frame["t"] = due
                self._ingest_frame(frame)
            if not self.loop:
                break
        self.finished.set()


def _mocap_worker(backend: str, cfg: dict[str, str], out: Any, stop: Any) -> None:
    """Child process: connect with ``motioncapture`` and forward frames to ``out``.

    Runs in its own process because the ``motioncapture`` bindings keep the GIL while
    they block (the Vicon backend waits forever for an absent server).
    """
    try:
        import motioncapture
        mc = motioncapture.connect(backend, cfg)
    except Exception as exc:  # noqa: BLE001 - sent to the parent as a message
        out.put(("error", f"cannot connect to {backend} motion capture: {exc}"))
        return
    out.put(("connected", backend))
    while not stop.is_set():
        mc.waitForNextFrame()
        bodies = []
        for name, rb in mc.rigidBodies.items():
            p, q = rb.position, rb.rotation
            bodies.append({"name": name, "x": float(p[0]), "y": float(p[1]),
                           "z": float(p[2]), "q": [q.w, q.x, q.y, q.z]})
        try:
            out.put_nowait(("frame", time.time(), bodies))
        except queue.Full:
            pass


class MotionCapturePoseSource(PoseSource):
    """Motion capture (Vicon, OptiTrack, Qualisys, VRPN, mock) via ``motioncapture``.

    The connection and frame loop run in a child process so that a blocking backend
    (Vicon without a server) never stalls the bridge; a source that never delivers
    frames shows up as an infinite robot age, which the mocap watchdog turns into a stop.

    Parameters
    ----------
    backend : str
        One of :data:`MOCAP_BACKENDS`.
    hostname : str
        Server address (for ``mock``: the rigid bodies, ``"name(x,y,z,qw,qx,qy,qz);..."``).
    options : dict, optional
        Extra ``motioncapture.connect`` settings (all values strings).
    """

    def __init__(self, backend: str, hostname: str = "", *,
                 options: Mapping[str, str] | None = None, **kwargs: Any) -> None:
        kwargs.setdefault("validator", SampleValidator(max_age=None))
        super().__init__(**kwargs)
        if backend not in MOCAP_BACKENDS:
            raise BridgeError(f"mocap backend {backend!r}: expected one of {list(MOCAP_BACKENDS)}")
        self.backend = backend
        self.cfg = {str(k): str(v) for k, v in (options or {}).items()}
        if backend == "mock":
            self.cfg.setdefault("rigid_bodies", hostname)
        else:
            self.cfg.setdefault("hostname", hostname)
        self.connected = threading.Event()
        self._proc: Any = None

    def _run(self) -> None:
        ctx = mp.get_context("spawn")
        out = ctx.Queue(maxsize=100)
        stop = ctx.Event()
        self._proc = ctx.Process(target=_mocap_worker, args=(self.backend, self.cfg, out, stop),
                                 daemon=True, name=f"mocap-{self.backend}")
        self._proc.start()
        self._proc_stop = stop
        while not self._stop.is_set():
            try:
                item = out.get(timeout=0.1)
            except queue.Empty:
                if not self._proc.is_alive() and self.error is None:
                    self.error = f"{self.backend} motion capture worker exited"
                continue
            if item[0] == "frame":
                self._ingest_frame({"t": item[1], "bodies": item[2]})
            elif item[0] == "connected":
                self.connected.set()
            else:
                self.error = item[1]
                log.error("%s", item[1])

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self._proc is not None:
            self._proc_stop.set()
            self._proc.join(timeout=0.5)
            if self._proc.is_alive():  # blocked inside the C++ backend
                self._proc.kill()
                self._proc.join(timeout=2.0)


def open_pose_source(spec: str, *, robot: str = "robot",
                     frame: FrameConvention | None = None,
                     validator: SampleValidator | None = None) -> PoseSource:
    """Build a pose source from a ``--mocap`` string.

    Accepted forms: ``udp:HOST:PORT`` (or ``udp:PORT``), ``replay:PATH`` (``.csv`` or
    ``.jsonl``), and ``BACKEND:HOST`` for a motioncapture backend
    (``vicon:192.168.1.10``, ``optitrack:...``, ``qualisys:...``, ``vrpn:...``,
    ``mock:robot(0,0,0,1,0,0,0)``).

    Raises
    ------
    BridgeError
        The string matches none of these.
    """
    kind, _, rest = spec.partition(":")
    kw: dict[str, Any] = {"robot": robot, "frame": frame}
    if validator is not None:
        kw["validator"] = validator
    if kind == "udp":
        host, _, port = rest.rpartition(":")
        try:
            return UdpPoseSource(host or "127.0.0.1", int(port), **kw)
        except ValueError:
            pass
    elif kind == "replay" and rest:
        return ReplayPoseSource(rest, **kw)
    elif kind in MOCAP_BACKENDS and (rest or kind == "mock"):
        return MotionCapturePoseSource(kind, rest, **kw)
    raise BridgeError(
        f"mocap source {spec!r}: expected udp:HOST:PORT, replay:FILE.csv|.jsonl or "
        f"BACKEND:HOST with BACKEND in {list(MOCAP_BACKENDS)}")

