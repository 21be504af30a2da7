"""MavlinkLink against the sim-vehicle over loopback UDP: commands, ACKs, setpoints, tlog.

The waits poll states (hw_helpers.wait_until: one hang guard); durations are asserted only
as lower bounds (a timeout honoured), which a loaded machine cannot break.
"""

from __future__ import annotations

import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hw_helpers import HANG, PoseObserver, free_tcp_port, free_udp_port, read_tlog, wait_until

from ompl_social.hardware.errors import BridgeError
from ompl_social.hardware.mavlink_link import (
    ROVER_MODES,
    MavlinkLink,
    check_connection_string,
    mavlink,
    mavlink_connection,
)
from ompl_social.hardware.sim_vehicle import SimVehicle, SimVehicleConfig


@pytest.fixture
def rig(tmp_path):
    """A sim-vehicle on udpin, a link on udpout, an observer of the true pose."""
    port = free_udp_port()
    obs = PoseObserver()
    sim = SimVehicle(SimVehicleConfig(listen=f"udpin:127.0.0.1:{port}", start=(1.0, 1.0, 0.0),
                                      guid_timeout=0.5, mocap_to=(("127.0.0.1", obs.port),)))
    sim.start()
    link = MavlinkLink(f"udpout:127.0.0.1:{port}", tlog=tmp_path / "run.tlog")
    link.wait_vehicle(HANG)
    yield sim, link, obs, tmp_path / "run.tlog"
    link.close()
    sim.stop()
    obs.close()


@pytest.mark.parametrize("url", ["udpin:127.0.0.1:14550", "udpout:10.0.0.2:14550",
                                 "tcp:127.0.0.1:5760", "tcpin:0.0.0.0:5760", "/dev/ttyUSB0",
                                 "/dev/ttyACM0,921600"])
def test_connection_strings_pymavlink_accepts(url):
    check_connection_string(url)


@pytest.mark.parametrize("url", ["udp://127.0.0.1:14550", "127.0.0.1:14550", "udpin:x:0",
                                 "http://vehicle", "", "udpout:host:99999"])
def test_bad_connection_strings_are_one_line_errors(url):
    with pytest.raises(BridgeError) as exc:
        MavlinkLink(url)
    assert "\n" not in str(exc.value)
    assert "expected" in str(exc.value) or "port" in str(exc.value)


def test_no_vehicle_is_a_clear_error():
    link = MavlinkLink(f"udpout:127.0.0.1:{free_udp_port()}")
    t0 = time.monotonic()
    with pytest.raises(BridgeError, match="no vehicle heartbeat"):
        link.wait_vehicle(0.5)
    assert time.monotonic() - t0 >= 0.5  # it waited the time it was given, then gave up
    link.close()


def test_discovery_ignores_heartbeats_with_autopilot_invalid():
    """A router's / GCS's own heartbeat (MAV_AUTOPILOT_INVALID) is not the vehicle."""
    addr = ("127.0.0.1", free_udp_port())
    link = MavlinkLink(f"udpin:{addr[0]}:{addr[1]}")
    try:
        gcs = mavlink_connection(f"udpout:{addr[0]}:{addr[1]}", source_system=255,
                                         source_component=190)
        for _ in range(3):
            gcs.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        assert wait_until(lambda: "HEARTBEAT" in link.latest)
        assert link.vehicle is None
        rover = mavlink_connection(f"udpout:{addr[0]}:{addr[1]}", source_system=7,
                                           source_component=1)
        rover.mav.heartbeat_send(mavlink.MAV_TYPE_GROUND_ROVER,
                                 mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 1, 4, 3)
        v = link.wait_vehicle(HANG)
        assert (v.system, v.component, v.custom_mode) == (7, 1, 4)
        gcs.close()
        rover.close()
    finally:
        link.close()


def test_discovery_modes_arming_and_velocity_setpoints(rig):
    sim, link, obs, _ = rig
    v = link.vehicle
    assert (v.system, v.component, v.autopilot) == (1, 1, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA)
    # setpoints before GUIDED + armed are ignored by the vehicle
    link.send_velocity(0.8, 0.0)
    assert wait_until(lambda: sim.setpoints_ignored >= 1)
    assert link.set_mode(ROVER_MODES["GUIDED"]).accepted
    assert link.arm(True).accepted
    assert wait_until(lambda: link.vehicle.armed and link.vehicle.custom_mode == 15)
    assert wait_until(lambda: obs.samples)
    x0 = obs.latest()[1]

    def forward_and_left() -> bool:  # one setpoint per poll: forward, counter-clockwise
        link.send_velocity(0.8, 0.5)
        _, x1, y1, h1 = obs.latest()
        return x1 - x0 > 0.3 and y1 > 1.0 and h1 > 0.2

    assert wait_until(forward_and_left, step=0.1), obs.latest()  # a wrong sign never gets there
    # a mode the rover does not have is refused
    assert link.set_mode(99).result == mavlink.MAV_RESULT_UNSUPPORTED


def test_guid_timeout_stops_the_vehicle_when_setpoints_stop(rig):
    sim, link, obs, _ = rig
    assert link.set_mode(ROVER_MODES["GUIDED"]).accepted and link.arm(True).accepted

    def fast() -> bool:
        link.send_velocity(1.0, 0.0)
        return obs.speed() > 0.5

    assert wait_until(fast, step=0.1)
    t_silent, before = time.monotonic(), sim.timeouts  # no setpoint from now on
    assert wait_until(lambda: sim.timeouts > before)  # GUID_TIMEOUT: it drops the target
    lat = obs.wait_stopped(t_silent)
    assert sim.speed == 0.0
    print(f"GUID_TIMEOUT 0.5 s: stopped {lat:.2f} s after the last setpoint")


def test_nan_setpoint_is_ignored_by_the_vehicle_and_refused_by_the_link(rig):
    sim, link, obs, _ = rig
    assert link.set_mode(ROVER_MODES["GUIDED"]).accepted and link.arm(True).accepted
    with pytest.raises(ValueError):
        link.send_velocity(math.nan, 0.0)
    # a NaN that reaches the wire anyway (another sender) is dropped by the vehicle
    n = sim.setpoints_ignored
    link.send(link.conn.mav.set_position_target_local_ned_encode(
        0, 1, 1, 8, 1511, 0, 0, 0, math.nan, 0, 0, 0, 0, 0, 0, 0))
    assert wait_until(lambda: sim.setpoints_ignored == n + 1)
    assert sim.speed == 0.0


def test_prearm_failure_is_reported():
    port = free_udp_port()
    sim = SimVehicle(SimVehicleConfig(listen=f"udpin:127.0.0.1:{port}", prearm_ok=False)).start()
    link = MavlinkLink(f"udpout:127.0.0.1:{port}")
    try:
        link.wait_vehicle(HANG)
        res = link.arm(True)
        assert res.result == mavlink.MAV_RESULT_FAILED and res.attempts == 1
        assert wait_until(lambda: "STATUSTEXT" in link.latest)
        assert "PreArm" in link.latest["STATUSTEXT"].text
    finally:
        link.close()
        sim.stop()


def test_command_retries_then_times_out_when_the_vehicle_goes_away(rig):
    sim, link, _, tlog = rig
    sim.stop()
    t0 = time.monotonic()
    res = link.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1,), timeout=0.2, retries=2)
    elapsed = time.monotonic() - t0
    assert res.result is None and res.attempts == 3
    assert elapsed >= 3 * 0.2  # each attempt waited its timeout
    link.tlog.flush()
    sent = [m for m in read_tlog(tlog) if m.get_type() == "COMMAND_LONG"]
    assert [m.confirmation for m in sent[-3:]] == [0, 1, 2]


def test_tlog_has_both_directions_and_mavlogdump_reads_it(rig):
    sim, link, _, tlog = rig
    assert link.set_mode(ROVER_MODES["GUIDED"]).accepted
    link.heartbeat_if_due()
    link.send_vision_pose(1.0, 2.0, 0.0)
    link.send_odometry(1.0, 2.0, math.pi / 2)  # facing north: NED yaw 0

    def logged(component: int) -> set[str]:
        link.tlog.flush()
        return {m.get_type() for m in read_tlog(tlog) if m.get_srcComponent() == component}

    assert {"HEARTBEAT", "COMMAND_LONG", "VISION_POSITION_ESTIMATE", "ODOMETRY"} <= logged(191)
    assert wait_until(lambda: {"HEARTBEAT", "COMMAND_ACK", "LOCAL_POSITION_NED",
                               "ATTITUDE"} <= logged(1), step=0.1)
    msgs = read_tlog(tlog)
    hb = next(m for m in msgs if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 191)
    assert hb.type == mavlink.MAV_TYPE_ONBOARD_CONTROLLER
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_INVALID
    vis = next(m for m in msgs if m.get_type() == "VISION_POSITION_ESTIMATE")
    # ENU (1, 2, 0) heading 0 (east) -> NED n=2, e=1, yaw=pi/2
    assert (vis.x, vis.y, vis.z) == pytest.approx((2.0, 1.0, 0.0))
    assert vis.yaw == pytest.approx(math.pi / 2)
    odo = next(m for m in msgs if m.get_type() == "ODOMETRY")
    assert (odo.x, odo.y, odo.z) == pytest.approx((2.0, 1.0, 0.0))
    assert odo.q == pytest.approx([1.0, 0.0, 0.0, 0.0])
    assert odo.estimator_type == mavlink.MAV_ESTIMATOR_TYPE_MOCAP
    ts = [m._timestamp for m in msgs]
    assert all(abs(t - time.time()) < 60 for t in ts)
    dump = subprocess.run([sys.executable, str(Path(sys.executable).parent / "mavlogdump.py"),
                           "--types", "COMMAND_ACK", str(tlog)],
                          capture_output=True, text=True, timeout=HANG)
    assert dump.returncode == 0, dump.stderr
    assert "COMMAND_ACK {command : 176, result : 0" in dump.stdout


def test_bridge_reports_a_vehicle_that_refuses_to_arm(tmp_path):
    """Pre-arm failure: the bridge never drives, leaves the base stopped, and says why."""
    from ompl_social.hardware.bridge import Bridge
    from ompl_social.hardware.poses import UdpPoseSource
    from ompl_social.hardware.settings import BridgeState, HoldOutcome, StopReason

    port = free_udp_port()
    src = UdpPoseSource("127.0.0.1", 0).start()
    sim = SimVehicle(SimVehicleConfig(listen=f"udpin:127.0.0.1:{port}", prearm_ok=False,
                                      mocap_to=(("127.0.0.1", src.port),))).start()
    link = MavlinkLink(f"udpout:127.0.0.1:{port}", tlog=tmp_path / "r.tlog")
    try:
        bridge = Bridge(link, src, lambda _robot, _people: np.array([[3.0, 0.0]]),
                        bounds=(-5, -5, 5, 5))
        final = bridge.run(duration=HANG)  # a fault (exit 1), not bad input: it ends it
        assert final.state is BridgeState.STOPPED and final.reason is StopReason.COMMAND_FAILED
        assert final.message.startswith("vehicle refused arming: MAV_RESULT_FAILED")
        assert "vehicle says: PreArm: emulator pre-arm check failed" in final.message
        assert final.hold is HoldOutcome.CONFIRMED and sim.mode == 4
        assert final.hold_message == "HOLD confirmed"
        assert bridge.state is BridgeState.STOPPED and sim.speed == 0.0 and not sim.armed
        link.tlog.flush()
        sps = [m for m in read_tlog(tmp_path / "r.tlog")
               if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
        assert sps and all(m.vx == 0.0 for m in sps)
    finally:
        link.close()
        sim.stop()
        src.close()


def test_tcp_link_and_a_clear_message_when_it_drops():
    port = free_tcp_port()
    sim = SimVehicle(SimVehicleConfig(listen=f"tcpin:127.0.0.1:{port}")).start()
    links: list[MavlinkLink] = []

    def connected() -> bool:  # the vehicle's TCP server may not listen yet
        try:
            links.append(MavlinkLink(f"tcp:127.0.0.1:{port}"))
        except BridgeError:
            return False
        return True

    assert wait_until(connected, step=0.1)
    link = links[0]
    try:
        assert link.wait_vehicle(HANG).autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        assert link.set_mode(ROVER_MODES["GUIDED"]).accepted and link.arm(True).accepted
        sim.stop()  # the vehicle end of the TCP link goes away
        assert wait_until(lambda: link.error is not None)
        assert f"MAVLink link 'tcp:127.0.0.1:{port}' failed" in link.error
        assert "\n" not in link.error
    finally:
        link.close()


def test_tcp_connect_refused_is_a_clear_error():
    with pytest.raises(BridgeError, match="cannot open MAVLink connection 'tcp:127.0.0.1:"):
        MavlinkLink(f"tcp:127.0.0.1:{free_tcp_port()}")
