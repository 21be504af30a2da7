"""Test helpers for tests/hardware: free ports, a straight-line planner stand-in, a mocap
relay / observer on real UDP sockets, and a MAVProxy router process.

Nothing here is a mock of the bridge's peers: the relay forwards real datagrams, MAVProxy
is the real router, the planner is a clearly-labelled stand-in for ompl_social.cruising.

Every wait polls a state (:func:`wait_until`) with one generous deadline, :data:`HANG`, that
only guards against a hang: a loaded machine makes a wait take longer, never fail. The
tests assert states, counts and orders, not durations; latencies are printed (``-s``).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from ompl_social.hardware.mavlink_link import mavlink_connection

#: Seconds any wait may take before it counts as a hang: a guard, never a measurement.
HANG = 90.0


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class StraightLinePlanner:
    """TEST STAND-IN for the online cruise: straight lines through fixed waypoints.

    Returns the remaining waypoints (from the robot's position) as the sub-path, and
    None once the last one is within ``tol``.
    """

    def __init__(self, waypoints, tol: float = 0.25, delay: float = 0.0) -> None:
        self.waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 2)
        self.tol, self.delay = tol, delay
        self.i = 0
        self.calls = 0
        self.hang = threading.Event()  # set: the next call never returns (stale planner)

    def __call__(self, robot, _people):
        self.calls += 1
        if self.hang.is_set():
            threading.Event().wait()
        if self.delay:
            time.sleep(self.delay)
        p = np.array([robot.x, robot.y])
        while self.i < len(self.waypoints) and np.hypot(*(self.waypoints[self.i] - p)) < self.tol:
            self.i += 1
        if self.i >= len(self.waypoints):
            return None
        return np.vstack([p, self.waypoints[self.i:]])


class PoseObserver:
    """Records the robot's true pose from a sim-vehicle mocap stream (real UDP).

    Each sample keeps its local receipt time (``time.monotonic()``, what :meth:`since`
    selects by) and the sender's own stamp, from which speeds are computed: a late or
    bunched delivery on a loaded machine changes when a pose arrives, not its motion.
    """

    def __init__(self, name: str = "robot") -> None:
        self.name = name
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.1)
        self.port = self.sock.getsockname()[1]
        #: (received, x, y, yaw, sent): monotonic receipt, pose, the frame's wall-clock t
        self.samples: list[tuple[float, float, float, float, float]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(65536)
            except (TimeoutError, OSError):
                continue
            frame = json.loads(data)
            for b in frame["bodies"]:
                if b["name"] == self.name:
                    with self._lock:
                        self.samples.append((time.monotonic(), b["x"], b["y"], b["yaw"],
                                             float(frame["t"])))

    def _since(self, t0: float) -> np.ndarray:
        with self._lock:
            return np.array([s for s in self.samples if s[0] >= t0]).reshape(-1, 5)

    def since(self, t0: float) -> np.ndarray:
        """Samples received at or after ``t0`` (monotonic): rows (received, x, y, yaw)."""
        return self._since(t0)[:, :4]

    def latest(self) -> tuple[float, float, float, float]:
        with self._lock:
            return self.samples[-1][:4]

    def count_since(self, t0: float) -> int:
        with self._lock:
            return sum(1 for s in self.samples if s[0] >= t0)

    def speed(self, window: float = 0.2) -> float:
        """Speed (m/s) over the last ``window`` s of the sender's clock (nan: < 2 samples)."""
        with self._lock:
            last = self.samples[-60:]
        s = np.array([r for r in last if r[4] >= last[-1][4] - window]).reshape(-1, 5) \
            if last else np.zeros((0, 5))
        if len(s) < 2 or s[-1, 4] <= s[0, 4]:
            return math.nan
        return float(np.hypot(s[-1, 1] - s[0, 1], s[-1, 2] - s[0, 2]) / (s[-1, 4] - s[0, 4]))

    def moved_since(self, t0: float) -> float:
        """How far (m) the robot got from where it was at ``t0``: the largest distance of
        the poses received since then from the first of them."""
        s = self.since(t0)
        return float(np.hypot(*(s[:, 1:3] - s[0, 1:3]).T).max()) if len(s) else 0.0

    def stopped_at(self, t0: float, eps: float = 0.02, hold: float = 0.3) -> float | None:
        """Receipt time of the first sample at or after ``t0`` from which the robot moved
        slower than ``eps`` m/s for ``hold`` s (the sender's clock), or None."""
        s = self._since(t0)
        if len(s) < 3:
            return None
        sent = s[:, 4]
        v = np.hypot(np.diff(s[:, 1]), np.diff(s[:, 2])) / np.maximum(np.diff(sent), 1e-6)
        for i in range(len(v)):
            within = int(np.sum(sent[i + 1:] <= sent[i] + hold))
            if sent[-1] - sent[i] >= hold and np.all(v[i:i + 1 + within] < eps):
                return float(s[i, 0])
        return None

    def wait_stopped(self, t0: float, eps: float = 0.03) -> float:
        """Wait until the robot is at rest after ``t0``; how long after ``t0`` it came to
        rest (s, for the printed measurements only)."""
        assert wait_until(lambda: self.stopped_at(t0, eps=eps) is not None), \
            f"still moving at {self.speed():.2f} m/s"
        stopped = self.stopped_at(t0, eps=eps)
        assert stopped is not None
        return stopped - t0

    def wait_still(self, t0: float, n: int = 30, tol: float = 0.02) -> None:
        """Wait for ``n`` poses received since ``t0`` and assert the robot stayed within
        ``tol`` m all along (a count of samples, not a stretch of time)."""
        assert wait_until(lambda: self.count_since(t0) >= n), "no mocap stream"
        assert self.moved_since(t0) < tol, f"moved {self.moved_since(t0):.3f} m"

    def close(self) -> None:
        self._stop.set()
        self._t.join(timeout=10)
        self.sock.close()


class MocapRelay:
    """Forwards mocap datagrams to the bridge; can pause (stale mocap) or inject packets."""

    def __init__(self, to_port: int) -> None:
        self.to = ("127.0.0.1", to_port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.1)
        self.port = self.sock.getsockname()[1]
        self.out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.paused = threading.Event()
        self.forwarded = 0
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(65536)
            except (TimeoutError, OSError):
                continue
            if not self.paused.is_set():
                self.out.sendto(data, self.to)
                self.forwarded += 1

    def inject(self, data: bytes) -> None:
        self.out.sendto(data, self.to)

    def close(self) -> None:
        self._stop.set()
        self._t.join(timeout=10)
        self.sock.close()
        self.out.close()


def mavproxy_command(master: str, outs: list[str], state_dir: Path) -> list[str]:
    exe = shutil.which("mavproxy.py", path=str(Path(sys.executable).parent)) or "mavproxy.py"
    cmd = [sys.executable, exe, f"--master={master}", "--daemon", "--non-interactive",
           f"--state-basedir={state_dir}", "--default-modules=", "--logfile",
           str(state_dir / "mavproxy.tlog")]
    cmd += [f"--out={o}" for o in outs]
    return cmd


class MavproxyRouter:
    """MAVProxy as a headless router between a vehicle (master) and the bridge (out)."""

    def __init__(self, master: str, outs: list[str], state_dir: Path) -> None:
        state_dir.mkdir(parents=True, exist_ok=True)
        self.log = open(state_dir / "mavproxy.out", "wb")
        self.proc = subprocess.Popen(mavproxy_command(master, outs, state_dir),
                                     stdout=self.log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)

    def kill(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=5)
        self.log.close()


def read_tlog(path) -> list:
    """All messages of a tlog, parsed by pymavlink, with their ``_timestamp``."""
    mlog = mavlink_connection(str(path))
    out = []
    while True:
        m = mlog.recv_match()
        if m is None:
            break
        if m.get_type() != "BAD_DATA":
            out.append(m)
    mlog.close()
    return out


def wait_until(pred, guard: float = HANG, step: float = 0.02) -> bool:
    """Poll ``pred`` until it holds (True), or False once ``guard`` s pass: a hang."""
    deadline = time.monotonic() + guard
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(step)
    return bool(pred())


def tlog_setpoints(path, after: float = -math.inf) -> list:
    """The SET_POSITION_TARGET_LOCAL_NED messages of a tlog stamped after ``after`` (wall
    clock, as the tlog's stamps)."""
    return [m for m in read_tlog(path) if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"
            and m._timestamp > after]


def wait_tlog_setpoints(path, n: int, after: float = -math.inf) -> list:
    """Wait until the tlog (written as the run goes) holds ``n`` setpoints stamped after
    ``after``; those setpoints."""
    assert wait_until(lambda: len(tlog_setpoints(path, after)) >= n, step=0.1), \
        f"fewer than {n} setpoints in {path}"
    return tlog_setpoints(path, after)


class UdpLinkRelay:
    """A two-way UDP forwarder between a MAVLink client (udpout to :attr:`port`) and a
    vehicle on ``udpin:127.0.0.1:vehicle_port``; ``down`` drops both directions, like a
    router that went away."""

    def __init__(self, vehicle_port: int) -> None:
        self.vehicle = ("127.0.0.1", vehicle_port)
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.front.settimeout(0.05)
        self.port = self.front.getsockname()[1]
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind(("127.0.0.1", 0))
        self.back.settimeout(0.05)
        self.client: tuple[str, int] | None = None
        self.down = threading.Event()
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._pump, args=(True,), daemon=True),
                         threading.Thread(target=self._pump, args=(False,), daemon=True)]
        for t in self._threads:
            t.start()

    def _pump(self, outbound: bool) -> None:
        src = self.front if outbound else self.back
        while not self._stop.is_set():
            try:
                data, addr = src.recvfrom(65536)
            except (TimeoutError, OSError):
                continue
            if self.down.is_set():
                continue
            try:
                if outbound:
                    self.client = addr
                    self.back.sendto(data, self.vehicle)
                elif self.client is not None:
                    self.front.sendto(data, self.client)
            except OSError:
                pass

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=10)
        self.front.close()
        self.back.close()


class BridgeRig:
    """The part every bridge test rig shares: the bridge on a thread, its result or error,
    the observer's view of the vehicle and the bridge's tlog.

    A rig sets ``link``, ``tlog`` and ``obs`` in its ``__init__``, builds its ``Bridge`` and
    hands it to :meth:`launch`; its ``close`` calls :meth:`stop_bridge` first.
    """

    link: Any
    tlog: Path
    obs: PoseObserver

    def __init__(self) -> None:
        self.bridge: Any = None
        self.result: Any = None
        self.error: BaseException | None = None
        self.ticks = 0  # statuses the bridge published: one per setpoint-loop tick
        self._thread: threading.Thread | None = None

    def launch(self, bridge: Any, duration: float | None = None) -> Any:
        """Run ``bridge`` (for ``duration`` s; None: until stopped) on a daemon thread,
        counting its ticks; returns it."""
        self.bridge = bridge
        then = bridge.on_status

        def on_status(st: Any) -> None:
            self.ticks += 1  # only the loop thread writes it
            if then is not None:
                then(st)

        bridge.on_status = on_status

        def run() -> None:
            try:
                self.result = bridge.run(duration=duration)
            except BaseException as exc:  # the test re-raises it in join()
                self.error = exc

        self._thread = threading.Thread(target=run, daemon=True)
        self._thread.start()
        return bridge

    def wait_driving(self, speed: float = 0.3) -> None:
        """Wait until the observed vehicle drives faster than ``speed`` (m/s)."""
        assert wait_until(lambda: self.obs.samples and self.obs.speed() > speed), \
            (self.bridge.status, self.error)

    def wait_ticks(self, n: int) -> None:
        """Wait until the setpoint loop has run ``n`` more ticks."""
        start = self.ticks
        assert wait_until(lambda: self.ticks >= start + n), (self.bridge.status, self.error)

    def wait_state(self, state: Any) -> float:
        """Wait until the bridge's published status is in ``state``; the wall-clock time it
        was seen there (every setpoint stamped later was made in that state or after)."""
        assert wait_until(lambda: self.bridge.status is not None
                          and self.bridge.status.state is state), \
            (self.bridge.status, self.error)
        return time.time()

    def join(self, guard: float = HANG) -> Any:
        """Wait for the bridge's run to end; its result, or its exception raised here."""
        assert self._thread is not None
        self._thread.join(guard)
        assert not self._thread.is_alive(), "bridge did not end"
        if self.error is not None:
            raise self.error
        return self.result

    def messages(self) -> list:
        """Every message of the bridge's tlog so far."""
        self.link.tlog.flush()
        return read_tlog(self.tlog)

    def stop_bridge(self, timeout: float) -> None:
        if self.bridge is not None:
            self.bridge.request_stop()
            if self._thread is not None:
                self._thread.join(timeout)
