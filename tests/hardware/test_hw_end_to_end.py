"""End to end: bridge -> MAVProxy (real router) -> sim-vehicle, mocap from the emulator.

Topology (all 127.0.0.1, free ports)::

    sim-vehicle (udpin:V) <- MAVProxy --master=udpout:V --out=udpout:B -> bridge (udpin:B)
    sim-vehicle mocap --> relay (pause / inject) --> bridge's UDP pose source
                     \\-> observer (the test's view of the true pose)

Each fault test states what the base must do and checks it on the vehicle's true pose,
on the bridge's state, and in the bridge's tlog.
"""

from __future__ import annotations

import dataclasses
import json
import math
import threading
import time

import numpy as np
import pytest
from hw_helpers import (
    BridgeRig,
    MavproxyRouter,
    MocapRelay,
    PoseObserver,
    StraightLinePlanner,
    free_udp_port,
    wait_until,
)

from ompl_social.cruising.pursuit import PursuitConfig
from ompl_social.hardware.bridge import Bridge
from ompl_social.hardware.mavlink_link import MavlinkLink, mavlink
from ompl_social.hardware.poses import UdpPoseSource
from ompl_social.hardware.safety import ESTOP_MESSAGE, EStop, SafetyConfig, UdpEStopListener
from ompl_social.hardware.settings import BridgeConfig, BridgeState, StopReason
from ompl_social.hardware.sim_vehicle import SimVehicle, SimVehicleConfig

BOUNDS = (0.0, 0.0, 6.0, 6.0)
PURSUIT = PursuitConfig(max_speed=0.6, max_yaw_rate=1.5, max_accel=1.5, lookahead=0.5)
SAFETY = SafetyConfig(mocap_timeout=0.3, planner_timeout=0.6, vehicle_timeout=1.0,
                      hold_after=0.2)
GUID_TIMEOUT = 0.4
STOP_EPS = 0.03  # m/s: "stopped"


class Rig(BridgeRig):
    def __init__(self, tmp_path, people=None) -> None:
        super().__init__()
        vport, bport = free_udp_port(), free_udp_port()
        self.tmp = tmp_path
        self.source = UdpPoseSource("127.0.0.1", 0).start()
        self.relay = MocapRelay(self.source.port)
        self.obs = PoseObserver()
        self.sim = SimVehicle(SimVehicleConfig(
            listen=f"udpin:127.0.0.1:{vport}", start=(1.0, 1.0, 0.0), guid_timeout=GUID_TIMEOUT,
            mocap_to=(("127.0.0.1", self.relay.port), ("127.0.0.1", self.obs.port))),
            people=people).start()
        self.router = MavproxyRouter(f"udpout:127.0.0.1:{vport}", [f"udpout:127.0.0.1:{bport}"],
                                     tmp_path / "mavproxy")
        self.tlog = tmp_path / "bridge.tlog"
        self.link = MavlinkLink(f"udpin:127.0.0.1:{bport}", tlog=self.tlog)
        self.estop = EStop()

    def start(self, planner, duration: float = 30.0, bounds=BOUNDS, safety=SAFETY,
              **bridge_kw) -> Bridge:
        return self.launch(Bridge(self.link, self.source, planner, bounds=bounds,
                                  pursuit=PURSUIT, safety=safety, estop=self.estop,
                                  config=BridgeConfig(connect_timeout=15.0, **bridge_kw)),
                           duration)

    def close(self) -> None:
        self.stop_bridge(10)
        self.router.kill()
        self.link.close()
        self.sim.stop()
        self.relay.close()
        self.obs.close()
        self.source.close()


@pytest.fixture
def rig(tmp_path):
    r = Rig(tmp_path)
    yield r
    r.close()


def setpoints(msgs, after: float = 0.0):
    return [m for m in msgs if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"
            and m._timestamp >= after]


def hold_requested(msgs, after: float = 0.0) -> bool:
    cmds = [m for m in msgs if m.get_type() == "COMMAND_LONG" and m._timestamp >= after
            and m.command == mavlink.MAV_CMD_DO_SET_MODE and m.param2 == 4]
    acks = [m for m in msgs if m.get_type() == "COMMAND_ACK" and m._timestamp >= after
            and m.command == mavlink.MAV_CMD_DO_SET_MODE and m.result == 0]
    return bool(cmds) and bool(acks)


def assert_clean_stream(msgs) -> None:
    """Never a NaN or out-of-range setpoint on the wire; always the 1511 / BODY_NED form."""
    sps = setpoints(msgs)
    assert sps
    for m in sps:
        assert m.type_mask == 1511 and m.coordinate_frame == 8
        assert math.isfinite(m.vx) and math.isfinite(m.yaw_rate)
        assert 0.0 <= m.vx <= PURSUIT.max_speed + 1e-6
        assert abs(m.yaw_rate) <= PURSUIT.max_yaw_rate + 1e-6


def stop_latency(rig: Rig, t_fault: float, limit: float) -> float:
    assert wait_until(lambda: rig.obs.stopped_at(t_fault, eps=STOP_EPS) is not None,
                      limit + 1.0), f"base still moving at {rig.obs.speed():.2f} m/s"
    return rig.obs.stopped_at(t_fault, eps=STOP_EPS) - t_fault


def test_cruise_to_waypoints_through_mavproxy(rig):
    wps = [(2.5, 1.0), (2.5, 2.5), (1.2, 2.5)]
    planner = StraightLinePlanner(wps, tol=0.25)
    t0 = time.time()
    rig.start(planner, forward_pose="vision")
    final = rig.join(40.0)
    assert final.state is BridgeState.DONE and final.reason is StopReason.FINISHED, final
    traj = rig.obs.since(0.0)
    for wp in wps:  # passed every waypoint
        assert np.min(np.hypot(traj[:, 1] - wp[0], traj[:, 2] - wp[1])) < 0.3
    assert np.hypot(traj[-1, 1] - 1.2, traj[-1, 2] - 2.5) < 0.35
    assert rig.sim.mode == 4  # left in HOLD
    assert wait_until(lambda: rig.obs.speed(0.3) < STOP_EPS, 1.0)  # and stopped
    msgs = rig.messages()
    assert_clean_stream(msgs)
    hbs = [m for m in msgs if m.get_type() == "HEARTBEAT"]
    assert (rig.link.vehicle.system, rig.link.vehicle.autopilot) == (1, 3)
    # fixed-rate stream (10 Hz) and 1 Hz companion heartbeats
    ts = np.array([m._timestamp for m in setpoints(msgs, t0)])
    assert np.median(np.diff(ts)) == pytest.approx(0.1, abs=0.03)
    ours = [m._timestamp for m in hbs if m.get_srcComponent() == 191]
    assert np.median(np.diff(ours)) == pytest.approx(1.0, abs=0.15)
    # the mocap pose forwarded to the vehicle in NED, >= 4 Hz
    vis = [m for m in msgs if m.get_type() == "VISION_POSITION_ESTIMATE"]
    assert len(vis) / (vis[-1]._timestamp - vis[0]._timestamp) > 4.0
    assert vis[0].yaw == pytest.approx(math.pi / 2, abs=0.05)  # started facing east
    assert (vis[-1].x, vis[-1].y) == pytest.approx((traj[-1, 2], traj[-1, 1]), abs=0.1)  # n=y
    # the pre-flight check, then GUIDED, then arming were acknowledged
    acks = [(m.command, m.result) for m in msgs if m.get_type() == "COMMAND_ACK"]
    assert acks[:3] == [(401, 0), (176, 0), (400, 0)]


SMALL = """\
name: small_lab
angle_unit: deg
map: {bounds: [0, 0, 6, 6]}
obstacles:
  - circle: {x: 4.6, y: 4.6, radius: 0.3}
    margin: 0.1
robot: {x: 1.0, y: 1.0, heading: 0, radius: 0.2}
people:
  - {id: a, x: 1.4, y: 4.6, heading: 0}
  - {id: b, x: 2.6, y: 4.6, heading: 180}
  - {id: c, x: 5.0, y: 1.6, heading: 180}
"""


def test_real_cruise_visits_every_oop_through_mavproxy(tmp_path):
    """The real online cruise (VMD-RRT*, OR-Tools tour) drives the emulated rover through
    MAVProxy to the OOP of every group, with people and robot from the emulator's mocap."""
    from ompl_social import analyse_scene, load_scenario
    from ompl_social.hardware.navigation import CruiseNavigator

    path = tmp_path / "small.yaml"
    path.write_text(SMALL)
    sc = load_scenario(path)

    def people(t: float):
        return [(p.id, float(x), float(y), float(h))
                for p, (x, y, h) in zip(sc.people, sc.poses(t), strict=True)]

    rig = Rig(tmp_path, people=people)
    try:
        planner = CruiseNavigator(sc)
        # every answer of the real cruise is a perception (and at sub-goals a plan): on a
        # loaded 2-core machine one can take longer than the 0.6 s the stand-in tests use;
        # the bridge's default is 2 s
        rig.start(planner, duration=90.0, bounds=sc.bounds,
                  safety=dataclasses.replace(SAFETY, planner_timeout=2.0))
        final = rig.join(100.0)
        assert final.state is BridgeState.DONE, final
        cruise = planner._cruise
        assert len(cruise.visited) == 2, cruise.visited
        # visited means A_r >= 0.9 (eq 25): position and heading, turned to on arrival
        assert all(a.arrive_rate >= sc.params.arrive_threshold for a in cruise.arrivals)
        traj = rig.obs.since(0.0)
        scene = analyse_scene(sc)
        for cands in scene.oops:  # the true pose reached an OOP of every group
            d = min(np.min(np.hypot(traj[:, 1] - c.position[0], traj[:, 2] - c.position[1]))
                    for c in cands)
            assert d < cruise.arrive_radius + 0.1
        people_xy = sc.poses()[:, :2]
        nearest = np.min(np.hypot(traj[:, 1, None] - people_xy[None, :, 0],
                                  traj[:, 2, None] - people_xy[None, :, 1]), axis=1)
        assert nearest.min() - sc.robot.radius >= sc.params.d_thres
        assert rig.sim.mode == 4  # left in HOLD
        assert_clean_stream(rig.messages())
    finally:
        rig.close()


def test_vehicle_link_lost_vehicle_stops_and_bridge_stops(rig):
    """MAVProxy dies mid-drive: the rover stops on its own (GUID_TIMEOUT) within
    GUID_TIMEOUT + 1 s; the bridge notices the silent vehicle after vehicle_timeout,
    goes to 'stopped' and keeps running without crashing."""
    rig.start(StraightLinePlanner([(5.0, 1.0)]))
    rig.wait_driving()
    t_fault = time.monotonic()
    t_wall = time.time()
    rig.router.kill()
    lat = stop_latency(rig, t_fault, GUID_TIMEOUT + 1.0)
    assert lat < GUID_TIMEOUT + 1.0
    # the published status (a snapshot per loop tick, what an operator sees), not the
    # bridge's live attribute, which changes a tick before the status says so
    assert wait_until(lambda: rig.bridge.status.state is BridgeState.STOPPED,
                      SAFETY.vehicle_timeout + 1.5), rig.bridge.status
    t_stopped = time.time()
    assert rig.bridge.reason is StopReason.VEHICLE_SILENT
    assert rig.bridge.message == f"vehicle silent for > {SAFETY.vehicle_timeout:g} s"
    assert rig.bridge.status.vehicle_age > SAFETY.vehicle_timeout
    time.sleep(0.5)
    assert rig.error is None and rig._thread.is_alive()
    msgs = rig.messages()
    # tlog: the vehicle's telemetry ends at the fault, our zero setpoints follow
    telemetry = [m for m in msgs if m.get_type() == "LOCAL_POSITION_NED"]
    assert telemetry and max(m._timestamp for m in telemetry) < t_wall + 0.3
    late = setpoints(msgs, t_stopped)
    assert late and all(m.vx == 0.0 and m.yaw_rate == 0.0 for m in late)
    assert_clean_stream(msgs)
    print(f"link lost: base stopped {lat:.2f} s after the router died")


def test_stale_mocap_stops_the_base_within_1s(rig):
    rig.start(StraightLinePlanner([(5.0, 1.0)]))
    rig.wait_driving()
    t_fault, t_wall = time.monotonic(), time.time()
    rig.relay.paused.set()  # mocap goes silent for the bridge
    lat = stop_latency(rig, t_fault, 1.0)
    assert lat < 1.0
    assert rig.bridge.state is BridgeState.STOPPED
    assert rig.bridge.reason is StopReason.MOCAP_STALE and "mocap stale" in rig.bridge.message
    assert wait_until(lambda: rig.sim.mode == 4, 1.5)  # then HOLD
    msgs = rig.messages()
    zero = [m for m in setpoints(msgs, t_wall) if m.vx == 0.0]
    assert zero and zero[0]._timestamp - t_wall < SAFETY.mocap_timeout + 0.25
    assert hold_requested(msgs, t_wall)
    assert_clean_stream(msgs)
    print(f"stale mocap: base stopped {lat:.2f} s after the stream paused")


def test_malformed_and_nan_mocap_are_rejected_and_never_reach_the_wire(rig):
    """Garbage between good frames is counted and ignored (the base keeps driving);
    garbage alone is no pose at all: stale mocap, the base stops within 1 s."""
    rig.start(StraightLinePlanner([(5.0, 1.0)]))
    rig.wait_driving()
    bad = [b"\x00\xff garbage", b'{"t": 1, "bodies": 7}',
           b'{"t": %f, "bodies": [{"name": "robot", "x": NaN, "y": 1, "yaw": 0}]}' % time.time(),
           json.dumps({"t": time.time(), "bodies": [
               {"name": "robot", "x": 1e12, "y": 1.0, "yaw": 0.0}]}).encode(),
           json.dumps({"t": time.time() - 30, "bodies": [
               {"name": "robot", "x": 4.0, "y": 4.0, "yaw": 1.0}]}).encode()]
    for _ in range(5):
        for b in bad:
            rig.relay.inject(b)
        time.sleep(0.05)
    assert wait_until(lambda: sum(rig.bridge.status.rejected.values()) >= 25, 2.0), \
        rig.bridge.status.rejected
    assert rig.bridge.state is BridgeState.DRIVING and rig.obs.speed() > 0.3
    # now only garbage
    t_fault = time.monotonic()
    rig.relay.paused.set()
    stop_evt = threading.Event()

    def flood() -> None:
        while not stop_evt.is_set():
            for b in bad:
                rig.relay.inject(b)
            time.sleep(0.02)

    th = threading.Thread(target=flood, daemon=True)
    th.start()
    try:
        lat = stop_latency(rig, t_fault, 1.0)
    finally:
        stop_evt.set()
        th.join()
    assert lat < 1.0
    assert rig.bridge.reason is StopReason.MOCAP_STALE
    rej = rig.bridge.status.rejected
    assert rej.get("malformed", 0) >= 10 and rej.get("nan", 0) >= 5
    assert rej.get("out_of_range", 0) >= 5 and rej.get("stale", 0) >= 5
    assert_clean_stream(rig.messages())
    print(f"garbage-only mocap: base stopped {lat:.2f} s later; rejected {rej}")


def test_setpoint_leaving_the_geofence_is_replaced_by_a_stop(rig):
    """The planner asks for a point outside the map. Each setpoint that would leave the
    fence (within its 1 s horizon) goes out as a stop instead, so the base creeps up to
    the fence and comes to rest inside it; it never crosses the margin."""
    bounds = (0.0, 0.0, 3.5, 6.0)
    rig.start(StraightLinePlanner([(8.0, 1.0)]), bounds=bounds)
    rig.wait_driving()
    assert wait_until(lambda: rig.bridge.fence_stops > 0, 15.0)
    t_first = time.monotonic()
    lat = stop_latency(rig, t_first, 5.0)
    time.sleep(0.5)
    traj = rig.obs.since(0.0)
    assert traj[:, 1].max() < bounds[2] - 0.2  # never crossed the 0.2 m margin
    assert traj[-1, 1] > bounds[2] - 1.0  # and got close to it
    assert rig.bridge.state is BridgeState.DRIVING  # a fence stop is per setpoint, not a fault
    msgs = rig.messages()
    sps = setpoints(msgs)
    # the first refused setpoint: a moving command is followed by an immediate zero
    i = next(i for i, m in enumerate(sps) if m.vx == 0.0 and i > 0 and sps[i - 1].vx > 0.3)
    assert sps[i - 1].vx > 0.3 and sps[i].vx == 0.0
    late = setpoints(msgs, time.time() - 0.4)
    assert late and all(m.vx == 0.0 for m in late)
    assert_clean_stream(msgs)
    print(f"geofence: at rest {lat:.2f} s after the first refused setpoint, "
          f"max x {traj[:, 1].max():.2f} (fence {bounds[2] - 0.2})")


def test_udp_emergency_stop_is_latched(rig):
    listener = UdpEStopListener(rig.estop)
    try:
        rig.start(StraightLinePlanner([(5.0, 1.0)]))
        rig.wait_driving()
        t_fault, t_wall = time.monotonic(), time.time()
        import socket

        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(ESTOP_MESSAGE, ("127.0.0.1", listener.port))
        lat = stop_latency(rig, t_fault, 1.0)
        assert lat < 1.0
        assert rig.estop.tripped and rig.bridge.reason is StopReason.ESTOP
        assert rig.bridge.message.startswith("e-stop (udp message from 127.0.0.1:")
        time.sleep(1.0)  # the planner keeps answering, yet nothing moves again
        assert rig.bridge.state is BridgeState.STOPPED and rig.obs.speed(0.5) < STOP_EPS
        msgs = rig.messages()
        after = setpoints(msgs, t_wall + 0.15)
        assert after and all(m.vx == 0.0 and m.yaw_rate == 0.0 for m in after)
        assert hold_requested(msgs, t_wall)
        assert rig.sim.mode == 4
        print(f"e-stop: base stopped {lat:.2f} s after the datagram")
    finally:
        listener.close()


def test_stale_planner_stops_the_base(rig):
    planner = StraightLinePlanner([(5.0, 1.0)])
    rig.start(planner)
    rig.wait_driving()
    t_fault = time.monotonic()
    planner.hang.set()  # the next planner call never returns
    lat = stop_latency(rig, t_fault, SAFETY.planner_timeout + 1.0)
    assert lat < SAFETY.planner_timeout + 1.0
    assert rig.bridge.reason is StopReason.PLANNER_SILENT
    assert rig.bridge.message == f"planner silent for > {SAFETY.planner_timeout:g} s"
    assert rig.bridge.status.planner_age > SAFETY.planner_timeout
    assert_clean_stream(rig.messages())
    print(f"stale planner: base stopped {lat:.2f} s after the planner hung "
          f"(planner_timeout {SAFETY.planner_timeout} s)")
