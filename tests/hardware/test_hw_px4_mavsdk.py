"""The bridge against a PX4-style autopilot: the ``mavsdk`` wheel's bundled library
(libcmavsdk) configured as an AUTOPILOT, with its ActionServer (modes, arming, ACKs) and
MavlinkDirectServer (raw SET_POSITION_TARGET_LOCAL_NED) server plugins.

Poses come from a real UDP stream (a static robot); the autopilot does not move, so the
checks are on the protocol: OFFBOARD only after > 1 s of setpoints at > 2 Hz, arming,
accepted ACKs, setpoint form, and HOLD at the end.
"""

from __future__ import annotations

import json
import math
import socket
import threading
import time

import pytest
from hw_helpers import HANG, StraightLinePlanner, free_udp_port, read_tlog, wait_until
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action_server import ActionServer, AllowableFlightModes, FlightMode
from mavsdk.plugins.mavlink_direct_server import MavlinkDirectServer

from ompl_social.hardware.bridge import Bridge
from ompl_social.hardware.errors import BridgeError
from ompl_social.hardware.mavlink_link import MavlinkLink
from ompl_social.hardware.poses import UdpPoseSource
from ompl_social.hardware.samples import encode_frame
from ompl_social.hardware.settings import BridgeConfig, BridgeState, StopReason


class Px4Autopilot:
    """MAVSDK as the autopilot side, recording what it was asked to do."""

    def __init__(self, port: int) -> None:
        self.mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.AUTOPILOT))
        assert int(self.mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")) == 0
        sc = self.mavsdk.server_component()
        self.action = ActionServer(sc)
        self.direct = MavlinkDirectServer(sc)
        self.action.set_armable(True, True)
        self.action.set_disarmable(True, True)
        self.action.set_allowable_flight_modes(AllowableFlightModes(
            can_auto_mode=True, can_guided_mode=True, can_stabilize_mode=True))
        self.modes: list[tuple[float, FlightMode]] = []
        self.arms: list[tuple[float, bool]] = []
        self.setpoints: list[tuple[float, dict]] = []
        self._lock = threading.Lock()
        self.action.subscribe_flight_mode_change(self._on_mode)
        self.action.subscribe_arm_disarm(self._on_arm)
        self.direct.subscribe_message("SET_POSITION_TARGET_LOCAL_NED", self._on_setpoint)

    def _on_mode(self, _result, mode, _ud) -> None:
        with self._lock:
            self.modes.append((time.monotonic(), mode))

    def _on_arm(self, _result, arm, _ud) -> None:
        with self._lock:
            self.arms.append((time.monotonic(), bool(arm.arm)))

    def _on_setpoint(self, msg, _ud) -> None:
        with self._lock:
            self.setpoints.append((time.monotonic(), json.loads(msg.fields_json)))

    def close(self) -> None:
        self.mavsdk.destroy()


class StaticPoseStream:
    """Sends the robot's pose (static, like a parked base under mocap) over real UDP."""

    def __init__(self, port: int, pose=(1.0, 1.0, 0.0), hz: float = 30.0) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.port, self.pose, self.period = port, pose, 1.0 / hz
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            self.sock.sendto(encode_frame(time.time(), [("robot", *self.pose)]),
                             ("127.0.0.1", self.port))

    def close(self) -> None:
        self._stop.set()
        self._t.join(1)
        self.sock.close()


@pytest.fixture
def px4(tmp_path):
    port = free_udp_port()
    ap = Px4Autopilot(port)
    source = UdpPoseSource("127.0.0.1", 0).start()
    stream = StaticPoseStream(source.port)
    link = MavlinkLink(f"udpout:127.0.0.1:{port}", tlog=tmp_path / "px4.tlog")
    yield ap, source, link, tmp_path / "px4.tlog"
    link.close()
    stream.close()
    source.close()
    ap.close()


def _received(ap: Px4Autopilot, after: float = -math.inf) -> list[dict]:
    with ap._lock:
        return [f for t, f in ap.setpoints if t > after]


def test_offboard_after_streaming_arming_and_setpoints_accepted(px4):
    ap, source, link, tlog = px4
    bridge = Bridge(link, source, StraightLinePlanner([(3.0, 1.0)]), bounds=(0, 0, 5, 5),
                    config=BridgeConfig(autopilot="px4", px4_prestream=1.3, connect_timeout=60,
                                        vehicle_types=None))  # MAVSDK says MAV_TYPE_GENERIC
    result = {}
    th = threading.Thread(target=lambda: result.setdefault("s", bridge.run()), daemon=True)
    th.start()
    assert wait_until(lambda: bridge.state is BridgeState.DRIVING), bridge.status
    t_drive = time.monotonic()
    # driving east: the velocity vector the autopilot receives points east (NED vy)
    assert wait_until(lambda: any(f["vy"] > 0.1 for f in _received(ap, t_drive)))
    bridge.request_stop()
    th.join(HANG)
    assert not th.is_alive() and result["s"].state is BridgeState.STOPPED
    assert result["s"].reason is StopReason.RUN_ENDED

    offboard = [t for t, m in ap.modes if m == FlightMode.OFFBOARD]
    assert offboard, ap.modes
    t_off = offboard[0]
    # PX4's rule, > 1 s of setpoints before the OFFBOARD switch: the autopilot had them,
    # and the bridge sent the switch px4_prestream (1.3 s) after its first one (its tlog;
    # the > 2 Hz is the loop's 10 Hz, which its own watchdog keeps or stops the run)
    assert len([t for t, _ in ap.setpoints if t < t_off]) >= 3
    link.tlog.flush()
    msgs = read_tlog(tlog)
    first_sp = next(m._timestamp for m in msgs if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED")
    switch = next(m._timestamp for m in msgs if m.get_type() == "COMMAND_LONG"
                  and m.command == 176 and m.param2 == 6)
    assert switch - first_sp >= 1.3 - 1e-3
    assert ap.arms and ap.arms[0][1] is True and ap.arms[0][0] > t_off
    # the setpoints the autopilot received while driving: the world velocity vector a PX4
    # rover follows (LOCAL_NED, velocity only), pointing east along the path (NED vy)
    fields = _received(ap, t_drive)
    assert fields and all(f["type_mask"] == 3527 and f["coordinate_frame"] == 1
                          for f in fields)
    assert max(f["vy"] for f in fields) > 0.1
    assert max(abs(f["vx"]) for f in fields) < 0.05
    # stopped at the end: HOLD (PX4 AUTO.LOITER) requested, last setpoints zero
    assert wait_until(lambda: any(m == FlightMode.HOLD for _, m in ap.modes)), ap.modes
    assert wait_until(lambda: _received(ap)[-1]["vx"] == 0.0 and _received(ap)[-1]["vy"] == 0.0)
    acks = [(m.command, m.result) for m in msgs if m.get_type() == "COMMAND_ACK"]
    assert (176, 0) in acks and (400, 0) in acks


def test_auto_detection_refuses_a_generic_autopilot(px4):
    """MAVSDK's autopilot heartbeat says MAV_AUTOPILOT_GENERIC: neither ArduPilot nor PX4."""
    ap, source, link, _ = px4
    bridge = Bridge(link, source, StraightLinePlanner([(3.0, 1.0)]), bounds=(0, 0, 5, 5),
                    config=BridgeConfig(connect_timeout=60))
    with pytest.raises(BridgeError, match="--autopilot"):
        bridge.run()
    assert ap.modes == [] and ap.arms == []
