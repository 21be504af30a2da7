"""Test helpers for tests/hardware: free ports, a straight-line planner stand-in, a mocap
relay / observer on real UDP sockets, and a MAVProxy router process.

Nothing here is a mock of the bridge's peers: the relay forwards real datagrams, MAVProxy
is the real router, the planner is a clearly-labelled stand-in for ompl_social.cruising.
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
    """Records the robot's true pose from a sim-vehicle mocap stream (real UDP)."""

    def __init__(self, name: str = "robot") -> None:
        self.name = name
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.1)
        self.port = self.sock.getsockname()[1]
        self.samples: list[tuple[float, float, float, float]] = []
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
                        self.samples.append((time.monotonic(), b["x"], b["y"], b["yaw"]))

    def since(self, t0: float) -> np.ndarray:
        with self._lock:
            return np.array([s for s in self.samples if s[0] >= t0]).reshape(-1, 4)

    def latest(self) -> tuple[float, float, float, float]:
        with self._lock:
            return self.samples[-1]

    def speed(self, window: float = 0.2) -> float:
        """Speed over the last ``window`` seconds (m/s)."""
        now = time.monotonic()
        s = self.since(now - window)
        if len(s) < 2:
            return math.nan
        return float(np.hypot(s[-1, 1] - s[0, 1], s[-1, 2] - s[0, 2]) / (s[-1, 0] - s[0, 0]))

    def stopped_at(self, t0: float, eps: float = 0.02, hold: float = 0.3) -> float | None:
        """First time >= t0 after which the robot moved < eps m/s for ``hold`` seconds."""
        s = self.since(t0)
        if len(s) < 3:
            return None
        v = np.hypot(np.diff(s[:, 1]), np.diff(s[:, 2])) / np.maximum(np.diff(s[:, 0]), 1e-6)
        for i in range(len(v)):
            window = s[i + 1:, 0] <= s[i, 0] + hold
            if s[-1, 0] - s[i, 0] >= hold and np.all(v[i:i + 1 + int(window.sum())] < eps):
                return float(s[i, 0])
        return None

    def close(self) -> None:
        self._stop.set()
        self._t.join(timeout=1)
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
        self._t.join(timeout=1)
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


def wait_until(pred, timeout: float, step: float = 0.02) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(step)
    return bool(pred())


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
            t.join(timeout=1)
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
        self._thread: threading.Thread | None = None

    def launch(self, bridge: Any, duration: float) -> Any:
        """Run ``bridge`` for ``duration`` seconds on a daemon thread; returns it."""
        self.bridge = bridge

        def run() -> None:
            try:
                self.result = bridge.run(duration=duration)
            except BaseException as exc:  # the test re-raises it in join()
                self.error = exc

        self._thread = threading.Thread(target=run, daemon=True)
        self._thread.start()
        return bridge

    def wait_driving(self, speed: float = 0.3, timeout: float = 20.0) -> None:
        """Wait until the observed vehicle drives faster than ``speed`` (m/s)."""
        assert wait_until(lambda: self.obs.samples and self.obs.speed() > speed, timeout), \
            (self.bridge.status, self.error)

    def join(self, timeout: float = 30.0) -> Any:
        """Wait for the bridge's run to end; its result, or its exception raised here."""
        assert self._thread is not None
        self._thread.join(timeout)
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
