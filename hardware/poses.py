"""Pose input: timestamped planar poses of the robot and of people in the world frame.

The UDP JSON stream (:class:`UdpPoseSource`) and file replay (:class:`ReplayPoseSource`)
live here, motion capture through ``motioncapture`` in :mod:`~ompl_social.hardware.mocap`;
:func:`open_pose_source` builds any of them from a ``--mocap`` string. Every source
(:class:`~ompl_social.hardware.pose_source.PoseSource`) turns its raw samples into
:class:`~ompl_social.hardware.samples.PoseSample` through one ``FrameConvention`` and one
``SampleValidator`` (:mod:`~ompl_social.hardware.samples`), so frame handling and rejection
rules are the same everywhere. Rejected samples are counted per reason and never passed on.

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
import math
import threading
import time
from pathlib import Path
from typing import Any

from ompl_social.inputs import read_text

from .errors import BridgeError
from .mocap import MOCAP_BACKENDS, MotionCapturePoseSource
from .pose_source import PoseSource
from .samples import FrameConvention, SampleValidator
from .udp import bind_udp

__all__ = ["UdpPoseSource", "ReplayPoseSource", "open_pose_source"]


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
