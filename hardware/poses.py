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
import threading
import time
from collections import Counter
from pathlib import Path
from typing import Any

from ompl_social.inputs import read_text

from .errors import BridgeError
from .samples import (
    FrameConvention,
    PoseSample,
    PoseSnapshot,
    RejectedSample,
    SampleValidator,
    encode_frame,
    number_field,
)
from .udp import bind_udp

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

#: Most bodies a source keeps (the robot and the people; perception accepts 5000 people),
#: the longest body name accepted, and after how many seconds unheard a body is forgotten
#: when a new one needs room.
MAX_BODIES, MAX_NAME, FORGET_AFTER = 1000, 256, 10.0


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
        except Exception as exc:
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
        """One datagram: counted and dropped when bad, never fatal to the receiver."""
        try:
            frame = json.loads(data)
        except (ValueError, UnicodeDecodeError, RecursionError):  # nested thousands deep
            self._reject("malformed")
            return
        try:
            self._ingest_frame(frame)
        except Exception as exc:  # a datagram must never stop the receiver
            log.warning("dropped a datagram: %s: %s", type(exc).__name__, exc)
            self._reject("malformed")

    def _ingest_frame(self, frame: Any, *, now_wall: float | None = None) -> None:
        """Validate one wire-format frame and store its accepted bodies."""
        if not isinstance(frame, dict) or not isinstance(frame.get("bodies"), list):
            self._reject("malformed")
            return
        try:
            t = number_field(frame, "t")
        except RejectedSample as r:
            self._reject(r.reason, max(1, len(frame["bodies"])))
            return
        for body in frame["bodies"]:
            self._ingest_body(t, body, now_wall)

    def _ingest_body(self, t: float, body: Any, now_wall: float | None = None) -> None:
        try:
            sample = self._validate(t, body, time.time() if now_wall is None else now_wall)
        except RejectedSample as r:
            self._reject(r.reason)
            return
        with self._lock:
            prev = self._latest.get(sample.name)
            if prev is None and len(self._latest) >= MAX_BODIES and not self._make_room():
                self._rejected["too_many_bodies"] += 1
                return
            if prev is not None and sample.t <= prev.t:
                self._rejected["out_of_order"] += 1
                return
            if prev is not None and self._jumped(prev, sample):
                self._rejected["jump"] += 1
                return
            self._latest[sample.name] = sample
            self._accepted += 1

    def _make_room(self) -> bool:
        """Forget bodies not heard of for :data:`FORGET_AFTER` s (lock held); whether there
        is now room for a new one (a sender inventing names cannot grow the store)."""
        horizon = time.monotonic() - FORGET_AFTER
        for name in [k for k, p in self._latest.items()
                     if p.received < horizon and k != self.robot_name]:
            del self._latest[name]
        return len(self._latest) < MAX_BODIES

    def _jumped(self, prev: PoseSample, sample: PoseSample) -> bool:
        """Faster than ``max_speed`` since a recent previous sample of the same body."""
        dt = sample.t - prev.t
        v = self.validator
        return dt < v.jump_window and math.hypot(sample.x - prev.x, sample.y - prev.y) > \
            v.max_speed * dt + 0.05

    def _validate(self, t: float, body: Any, now_wall: float) -> PoseSample:
        if not isinstance(body, dict) or not isinstance(body.get("name"), str) \
                or not 0 < len(body["name"]) <= MAX_NAME:
            raise RejectedSample("malformed")
        v = self.validator
        if v.max_age is not None and now_wall - t > v.max_age:
            raise RejectedSample("stale")
        if t - now_wall > v.max_future:
            raise RejectedSample("future")
        x, y = number_field(body, "x"), number_field(body, "y")
        pos = [x, y, number_field(body, "z")] if "z" in body else [x, y]
        try:
            if "q" in body:
                q = body["q"]
                if not isinstance(q, list) or len(q) != 4:
                    raise RejectedSample("malformed")
                quat = [number_field({"v": c}, "v") for c in q]
                wx, wy, heading = self.frame.to_world(pos, quaternion=quat)
            else:
                wx, wy, heading = self.frame.to_world(pos, yaw=number_field(body, "yaw"))
        except ValueError as exc:
            raise RejectedSample("malformed") from exc
        if not all(math.isfinite(c) for c in (wx, wy, heading)):
            raise RejectedSample("nan")
        if abs(wx) > v.max_abs or abs(wy) > v.max_abs:
            raise RejectedSample("out_of_range")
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


#: Largest replay file read (bytes): a day of 30 Hz poses of a few bodies.
MAX_REPLAY_BYTES = 256 * 2**20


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
        if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
            raise BridgeError("replay speed must be a positive finite number")
        self.speed, self.loop = speed, loop
        self.finished = threading.Event()
        # read and checked here, so a bad file is one error before anything runs
        self._table = self._rows()
        if not any(t is not None and math.isfinite(t) for t, _ in self._table):
            raise BridgeError(f"replay file {self.path}: no row with a readable time 't' "
                              f"({len(self._table)} rows; expected {self._expected()})")

    def _expected(self) -> str:
        return ("CSV rows t,name,x,y,yaw[,z]" if self.path.suffix.lower() == ".csv" else
                'JSON lines {"t": ..., "bodies": [...]}')

    def _rows(self) -> list[tuple[float | None, Any]]:
        """(relative t or None if unreadable, frame) in file order."""
        text = read_text(self.path, lambda why: BridgeError(f"replay file {self.path}: {why}"),
                         max_bytes=MAX_REPLAY_BYTES)
        if self.path.suffix.lower() != ".csv":
            return [_json_row(line) for line in text.splitlines() if line.strip()]
        reader = csv.DictReader(text.splitlines())
        try:
            missing = {"t", "name", "x", "y", "yaw"} - set(reader.fieldnames or ())
            if missing:
                raise BridgeError(f"replay file {self.path}: CSV header lacks {sorted(missing)}"
                                  " (expected t,name,x,y,yaw[,z])")
            return [_csv_row(row) for row in reader]
        except csv.Error as exc:  # a NUL byte, a field over the csv module's limit
            raise BridgeError(f"replay file {self.path}:{reader.line_num + 1}: not a valid CSV "
                              f"row ({exc})") from None

    def _run(self) -> None:
        rows = self._table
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


def _csv_row(row: dict[str, Any]) -> tuple[float | None, Any]:
    """One CSV replay row as (t or None if unreadable, frame of one body)."""
    body: dict[str, Any] = {"name": row.get("name")}
    try:
        t: float | None = float(row["t"])
        for k in ("x", "y", "yaw", "z"):
            if row.get(k) not in (None, ""):
                body[k] = float(row[k])
    except (TypeError, ValueError):
        t, body = None, {}
    return t, {"t": t, "bodies": [body]}


def _json_row(line: str) -> tuple[float | None, Any]:
    """One JSON-lines replay row as (t or None if unreadable, frame)."""
    try:
        frame = json.loads(line)
        return float(frame["t"]), frame
    except (ValueError, KeyError, TypeError, OverflowError, RecursionError):
        return None, line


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


# motion capture lives in its own module (child-process worker); imported last because it
# builds on PoseSource
from .mocap import MOCAP_BACKENDS, MotionCapturePoseSource  # noqa: E402
