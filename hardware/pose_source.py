"""The base of every pose source: validation, the latest-pose store, counters, lifetime.

A source (:mod:`~ompl_social.hardware.poses`: UDP and file replay;
:mod:`~ompl_social.hardware.mocap`: motion capture) feeds raw wire-format frames to
:meth:`PoseSource._ingest_frame` from its own thread; each body passes one
:class:`~ompl_social.hardware.samples.FrameConvention` and one
:class:`~ompl_social.hardware.samples.SampleValidator` (plus the per-body order and jump
checks here) or is counted as rejected by reason. The bridge reads
:meth:`PoseSource.snapshot`.
"""

from __future__ import annotations

import json
import logging
import math
import threading
import time
from collections import Counter
from typing import Any

from .samples import (
    FrameConvention,
    PoseSample,
    PoseSnapshot,
    RejectedSample,
    SampleValidator,
    number_field,
)

__all__ = ["PoseSource", "MAX_BODIES", "MAX_NAME", "FORGET_AFTER"]

log = logging.getLogger(__name__)

#: Most bodies a source keeps (the robot and the people; perception accepts 5000 people).
MAX_BODIES = 1000
#: Longest body name accepted (characters).
MAX_NAME = 256
#: Seconds unheard after which a body is forgotten when a new one needs room.
FORGET_AFTER = 10.0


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
