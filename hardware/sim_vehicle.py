"""A MAVLink vehicle emulator that behaves like an ArduPilot Rover, for rehearsals and tests.

It speaks MAVLink through pymavlink: heartbeat (GROUND_ROVER / ARDUPILOTMEGA), modes
MANUAL / HOLD / GUIDED via MAV_CMD_DO_SET_MODE, arming via MAV_CMD_COMPONENT_ARM_DISARM
with a pre-arm check, COMMAND_ACK for every command, velocity setpoints honoured only
when armed in GUIDED and dropped after GUID_TIMEOUT, unicycle kinematics with speed and
acceleration limits, LOCAL_POSITION_NED / ATTITUDE telemetry. Its true pose (and the
scenario's people, if given) go out as a mocap stream in the UDP JSON wire format that
:class:`~ompl_social.hardware.poses.UdpPoseSource` reads.

ArduPilot SITL cannot be installed from the package registries (docs/design.md, "MAVLink"); this
is its stand-in.
"""

from __future__ import annotations

import logging
import math
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ompl_social.hardware.errors import BridgeError
from ompl_social.hardware.mavlink_link import ROVER_MODES, check_connection_string, mavlink, mavutil
from ompl_social.hardware.poses import encode_frame

__all__ = ["SimVehicleConfig", "SimVehicle"]

log = logging.getLogger(__name__)

_MODE_NAMES = {v: k for k, v in ROVER_MODES.items()}


@dataclass(frozen=True, kw_only=True)
class SimVehicleConfig:
    """Emulator settings.

    Parameters
    ----------
    listen : str
        pymavlink connection string the vehicle serves (``udpin:HOST:PORT`` typically).
    system, component : int
        MAVLink identity (1 / 1 like an autopilot).
    start : tuple of float
        Initial world pose (x, y, heading), metres / radians.
    guid_timeout : float
        Seconds after which an unrefreshed velocity target is dropped (ArduPilot's
        GUIDED velocity timeout is 3 s).
    max_speed, max_yaw_rate, accel, yaw_accel : float
        Unicycle limits (m/s, rad/s, m/s^2, rad/s^2).
    physics_hz, telemetry_hz, mocap_hz : float
        Integration, telemetry and mocap stream rates.
    mocap_to : tuple of (host, port)
        UDP destinations of the mocap stream.
    robot_name : str
        Body name of the vehicle in the mocap stream.
    prearm_ok : bool
        Whether the pre-arm check passes (False: arming is refused with FAILED).
    """

    listen: str = "udpin:127.0.0.1:14550"
    system: int = 1
    component: int = 1
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    guid_timeout: float = 3.0
    max_speed: float = 1.5
    max_yaw_rate: float = 2.5
    accel: float = 2.0
    yaw_accel: float = 8.0
    physics_hz: float = 50.0
    telemetry_hz: float = 10.0
    mocap_hz: float = 30.0
    mocap_to: tuple[tuple[str, int], ...] = ()
    robot_name: str = "robot"
    prearm_ok: bool = True

    def __post_init__(self) -> None:
        check_connection_string(self.listen)
        for name in ("guid_timeout", "max_speed", "max_yaw_rate", "accel", "yaw_accel",
                     "physics_hz", "telemetry_hz", "mocap_hz"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise BridgeError(f"sim-vehicle {name} must be positive, got {v!r}")
        if len(self.start) != 3 or not all(math.isfinite(v) for v in self.start):
            raise BridgeError("sim-vehicle start must be three finite numbers (x, y, heading)")


class SimVehicle:
    """The emulator; :meth:`run` blocks, :meth:`start` runs it in a thread.

    Parameters
    ----------
    cfg : SimVehicleConfig
        Settings.
    people : callable, optional
        ``people(t) -> list of (name, x, y, heading)`` published with the mocap stream
        (``t`` seconds since start), e.g. a scenario's people.
    """

    def __init__(self, cfg: SimVehicleConfig,
                 people: Callable[[float], list[tuple[str, float, float, float]]] | None = None
                 ) -> None:
        self.cfg = cfg
        self.people = people
        self.x, self.y, self.heading = cfg.start
        self.speed = 0.0
        self.yaw_rate = 0.0
        self.mode = ROVER_MODES["HOLD"]
        self.armed = False
        self.target: tuple[float, float] = (0.0, 0.0)
        self.target_time = -math.inf
        self.setpoints_received = 0
        self.setpoints_ignored = 0
        self.timeouts = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._t0 = time.monotonic()
        try:
            self.conn = mavutil.mavlink_connection(
                cfg.listen, source_system=cfg.system, source_component=cfg.component)
        except Exception as exc:
            raise BridgeError(f"sim-vehicle cannot open {cfg.listen!r}: {exc}") from exc
        self._mocap = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._target_active = False

    # lifetime ---------------------------------------------------------------------------
    def start(self) -> SimVehicle:
        self._thread = threading.Thread(target=self.run, name="sim-vehicle", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.conn.close()
        self._mocap.close()

    def run(self) -> None:
        """Serve until :meth:`stop` (or KeyboardInterrupt)."""
        cfg = self.cfg
        dt = 1.0 / cfg.physics_hz
        next_hb = next_tel = next_mocap = time.monotonic()
        next_tick = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            self._receive(now)
            self._step(dt, now)
            if now >= next_hb:
                next_hb += 1.0
                self._send_heartbeat()
            if now >= next_tel:
                next_tel += 1.0 / cfg.telemetry_hz
                self._send_telemetry(now)
            if now >= next_mocap:
                next_mocap += 1.0 / cfg.mocap_hz
                self._publish_mocap(now)
            next_tick += dt
            delay = next_tick - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                next_tick = time.monotonic()

    # MAVLink ----------------------------------------------------------------------------
    def _send(self, msg: object) -> None:
        try:
            self.conn.mav.send(msg)
        except OSError:
            pass  # no peer yet (udpin before the first packet), or peer gone

    def _send_heartbeat(self) -> None:
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if self.mode == ROVER_MODES["GUIDED"]:
            base |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
        self._send(self.conn.mav.heartbeat_encode(
            mavlink.MAV_TYPE_GROUND_ROVER, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, base,
            self.mode, mavlink.MAV_STATE_ACTIVE if self.armed else mavlink.MAV_STATE_STANDBY))

    def _send_telemetry(self, now: float) -> None:
        ms = int((now - self._t0) * 1000)
        ve, vn = self.speed * math.cos(self.heading), self.speed * math.sin(self.heading)
        self._send(self.conn.mav.local_position_ned_encode(ms, self.y, self.x, 0.0, vn, ve,
                                                           0.0))
        yaw = math.atan2(math.cos(self.heading), math.sin(self.heading))  # pi/2 - heading
        self._send(self.conn.mav.attitude_encode(ms, 0.0, 0.0, yaw, 0.0, 0.0, -self.yaw_rate))

    def _ack(self, msg: object, command: int, result: int) -> None:
        self._send(self.conn.mav.command_ack_encode(
            command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))  # type: ignore[attr-defined]

    def _statustext(self, text: str) -> None:
        self._send(self.conn.mav.statustext_encode(mavlink.MAV_SEVERITY_WARNING,
                                                   text.encode()[:50]))

    def _receive(self, now: float) -> None:
        while True:
            try:
                msg = self.conn.recv_match(blocking=False)
            except OSError:
                return
            if msg is None:
                return
            mtype = msg.get_type()
            if mtype == "COMMAND_LONG" and msg.target_system in (0, self.cfg.system):
                self._command(msg)
            elif mtype == "SET_POSITION_TARGET_LOCAL_NED" and msg.target_system in (
                    0, self.cfg.system):
                self._setpoint(msg, now)

    def _command(self, msg: object) -> None:
        m = msg
        cmd = m.command  # type: ignore[attr-defined]
        if cmd == mavlink.MAV_CMD_DO_SET_MODE:
            mode = int(round(m.param2))  # type: ignore[attr-defined]
            if not int(m.param1) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED \
                    or mode not in _MODE_NAMES:  # type: ignore[attr-defined]
                self._ack(msg, cmd, mavlink.MAV_RESULT_UNSUPPORTED)
                return
            self.mode = mode
            if mode != ROVER_MODES["GUIDED"]:
                self._target_active = False
            log.info("sim-vehicle: mode %s", _MODE_NAMES[mode])
            self._ack(msg, cmd, mavlink.MAV_RESULT_ACCEPTED)
        elif cmd == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            arm = m.param1  # type: ignore[attr-defined]
            if arm == 1.0:
                if not self.cfg.prearm_ok:
                    self._statustext("PreArm: emulator pre-arm check failed")
                    self._ack(msg, cmd, mavlink.MAV_RESULT_FAILED)
                    return
                self.armed = True
            elif arm == 0.0:
                self.armed = False
                self._target_active = False
            else:
                self._ack(msg, cmd, mavlink.MAV_RESULT_DENIED)
                return
            log.info("sim-vehicle: %s", "armed" if self.armed else "disarmed")
            self._ack(msg, cmd, mavlink.MAV_RESULT_ACCEPTED)
        else:
            self._ack(msg, cmd, mavlink.MAV_RESULT_UNSUPPORTED)

    def _setpoint(self, msg: object, now: float) -> None:
        m = msg
        self.setpoints_received += 1
        if not (self.armed and self.mode == ROVER_MODES["GUIDED"]):
            self.setpoints_ignored += 1
            return
        mask, frame = m.type_mask, m.coordinate_frame  # type: ignore[attr-defined]
        vx, vy = m.vx, m.vy  # type: ignore[attr-defined]
        rate = m.yaw_rate  # type: ignore[attr-defined]
        if mask != 1511 and mask != 3559:
            self.setpoints_ignored += 1  # position / acceleration targets: not emulated
            return
        if mask == 3559:
            rate = 0.0
        if not all(math.isfinite(v) for v in (vx, vy, rate)):
            self.setpoints_ignored += 1
            return
        if frame in (mavlink.MAV_FRAME_BODY_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED):
            forward = vx
        elif frame == mavlink.MAV_FRAME_LOCAL_NED:
            # project the NED velocity on the vehicle's forward axis (negative: reverse)
            forward = vx * math.sin(self.heading) + vy * math.cos(self.heading)
        else:
            self.setpoints_ignored += 1
            return
        self.target = (forward, -rate)  # NED yaw rate is clockwise positive
        self.target_time = now
        self._target_active = True

    # physics ----------------------------------------------------------------------------
    def _step(self, dt: float, now: float) -> None:
        cfg = self.cfg
        v_t, w_t = 0.0, 0.0
        if self.armed and self.mode == ROVER_MODES["GUIDED"] and self._target_active:
            if now - self.target_time > cfg.guid_timeout:
                self._target_active = False
                self.timeouts += 1
                log.info("sim-vehicle: velocity target timed out (GUID_TIMEOUT)")
            else:
                v_t, w_t = self.target
        v_t = float(np.clip(v_t, -cfg.max_speed, cfg.max_speed))
        w_t = float(np.clip(w_t, -cfg.max_yaw_rate, cfg.max_yaw_rate))
        self.speed += float(np.clip(v_t - self.speed, -cfg.accel * dt, cfg.accel * dt))
        self.yaw_rate += float(np.clip(w_t - self.yaw_rate, -cfg.yaw_accel * dt,
                                       cfg.yaw_accel * dt))
        self.heading += self.yaw_rate * dt
        self.heading = math.atan2(math.sin(self.heading), math.cos(self.heading))
        self.x += self.speed * math.cos(self.heading) * dt
        self.y += self.speed * math.sin(self.heading) * dt

    def _publish_mocap(self, now: float) -> None:
        if not self.cfg.mocap_to:
            return
        bodies = [(self.cfg.robot_name, self.x, self.y, self.heading)]
        if self.people is not None:
            bodies += self.people(now - self._t0)
        data = encode_frame(time.time(), bodies)
        for addr in self.cfg.mocap_to:
            try:
                self._mocap.sendto(data, addr)
            except OSError:
                pass
