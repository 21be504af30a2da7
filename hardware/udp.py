"""The one way the bridge listens on UDP (mocap stream, e-stop messages)."""

from __future__ import annotations

import socket

from .errors import BridgeError

__all__ = ["bind_udp"]


def bind_udp(host: str, port: int, what: str, timeout: float = 0.1) -> socket.socket:
    """A UDP socket bound to ``host:port`` (0 picks a free port) with a receive timeout.

    Raises
    ------
    BridgeError
        One line naming ``what`` listens, for a port outside 0..65535 or a failed bind.
    """
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise BridgeError(f"{what} udp port {port!r}: expected an integer in 0..65535")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise BridgeError(f"cannot listen for {what} on udp {host}:{port}: {exc}") from exc
    sock.settimeout(timeout)
    return sock
