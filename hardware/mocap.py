"""Motion capture input through ``motioncapture`` (libmotioncapture), in a child process."""

from __future__ import annotations

import importlib
import logging
import multiprocessing as mp
import queue
import threading
import time
from collections.abc import Mapping
from typing import Any

from .errors import BridgeError
from .pose_source import PoseSource
from .samples import SampleValidator

__all__ = ["MOCAP_BACKENDS", "MotionCapturePoseSource"]

log = logging.getLogger(__name__)

#: Backends of the ``motioncapture`` package (libmotioncapture).
MOCAP_BACKENDS = ("vicon", "optitrack", "optitrack_closed_source", "qualisys", "vrpn", "mock")


def _mocap_worker(backend: str, cfg: dict[str, str], out: Any, stop: Any) -> None:
    """Child process: connect with ``motioncapture`` and forward frames to ``out``.

    Runs in its own process because the ``motioncapture`` bindings keep the GIL while
    they block (the Vicon backend waits forever for an absent server).
    """
    try:
        # the optional ``hardware`` extra (no type information: a module of Any)
        motioncapture = importlib.import_module("motioncapture")
        mc = motioncapture.connect(backend, cfg)
    except Exception as exc:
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
