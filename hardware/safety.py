"""Watchdogs and the latched emergency stop."""

from __future__ import annotations

import json
import logging
import math
import signal
import sys
import threading
import time
from dataclasses import dataclass
from typing import Any

from .errors import BridgeError
from .udp import bind_udp

__all__ = ["SafetyConfig", "EStop", "UdpEStopListener", "KeyEStopListener", "ESTOP_MESSAGE"]

log = logging.getLogger(__name__)

#: A UDP datagram that trips the e-stop (JSON ``{"estop": true}`` works too).
ESTOP_MESSAGE = b"ESTOP"


@dataclass(frozen=True, kw_only=True)
class SafetyConfig:
    """Timeouts after which the bridge stops the base (seconds).

    Parameters
    ----------
    planner_timeout : float
        The planner's last answer is older than this: stale planner.
    mocap_timeout : float
        The robot's last accepted pose is older than this: stale mocap.
    vehicle_timeout : float
        No heartbeat from the vehicle for this long: silent vehicle.
    hold_after : float
        Zero-velocity setpoints are streamed this long before HOLD is requested.
    loop_timeout : float
        Two setpoint-loop ticks further apart than this (the bridge process was
        frozen or starved): the bridge's own watchdog stops the base.
    people_timeout : float
        A person not seen for this long is dropped: the planner no longer gets their
        last pose (the status line counts them as expired).
    """

    planner_timeout: float = 2.0
    mocap_timeout: float = 0.5
    vehicle_timeout: float = 2.5
    hold_after: float = 0.3
    loop_timeout: float = 0.5
    people_timeout: float = 1.0

    def __post_init__(self) -> None:
        for name in ("planner_timeout", "mocap_timeout", "vehicle_timeout", "hold_after",
                     "loop_timeout", "people_timeout"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise BridgeError(f"safety {name} must be a positive number of seconds")


class EStop:
    """A latched emergency stop: once tripped, it stays tripped for the life of the object."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.reason: str | None = None
        self.tripped_at: float | None = None
        self._lock = threading.Lock()

    def trip(self, reason: str) -> None:
        """Trip the stop (thread- and signal-safe enough: sets an Event)."""
        with self._lock:
            if not self._event.is_set():
                self.reason = reason
                self.tripped_at = time.monotonic()
                self._event.set()
                log.warning("EMERGENCY STOP: %s", reason)

    @property
    def tripped(self) -> bool:
        return self._event.is_set()

    def install_signal(self, signum: int = signal.SIGUSR1) -> Any:
        """Trip on a POSIX signal (default SIGUSR1); main thread only. Returns old handler."""
        return signal.signal(signum, lambda s, _f: self.trip(f"signal {signal.Signals(s).name}"))


class UdpEStopListener:
    """Trip an :class:`EStop` on a UDP datagram ``ESTOP`` or ``{"estop": true}``.

    Parameters
    ----------
    estop : EStop
        What to trip.
    host, port : str, int
        Where to listen (port 0: a free one, see :attr:`port`).
    """

    def __init__(self, estop: EStop, host: str = "127.0.0.1", port: int = 0) -> None:
        self.estop = estop
        self._sock = bind_udp(host, port, "e-stop")
        self.port: int = self._sock.getsockname()[1]
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="estop-udp", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self._sock.recvfrom(4096)
            except TimeoutError:
                continue
            except OSError:
                return
            if data.strip() == ESTOP_MESSAGE or _is_json_estop(data):
                self.estop.trip(f"udp message from {addr[0]}:{addr[1]}")

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        self._sock.close()


def _is_json_estop(data: bytes) -> bool:
    try:
        obj = json.loads(data)
    except (ValueError, UnicodeDecodeError):
        return False
    return isinstance(obj, dict) and obj.get("estop") is True


class KeyEStopListener:
    """Trip an :class:`EStop` when a line starting with ``e`` or ``s`` is typed on stdin."""

    def __init__(self, estop: EStop, stream: Any = None) -> None:
        self.estop = estop
        self.stream = stream if stream is not None else sys.stdin
        self._thread = threading.Thread(target=self._run, name="estop-key", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        for line in self.stream:
            if line.strip().lower()[:1] in ("e", "s", " "):
                self.estop.trip("key on the console")
                return
