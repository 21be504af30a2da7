"""End to end: bridge -> MAVProxy (real router) -> sim-vehicle, mocap from the emulator.

Topology (all 127.0.0.1, free ports)::

    sim-vehicle (udpin:V) <- MAVProxy --master=udpout:V --out=udpout:B -> bridge (udpin:B)
    sim-vehicle mocap --> relay (pause / inject) --> bridge's UDP pose source
                     \\-> observer (the test's view of the true pose)

Each fault test states what the base must do and checks it on the vehicle's true pose,
on the bridge's state, and in the bridge's tlog. The tests wait for states (hw_helpers:
one hang guard, no time windows); the stop latencies are printed, not asserted (``-s``).
"""

from __future__ import annotations

import dataclasses
import math
import socket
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
from ompl_social.hardware.settings import BridgeConfig, BridgeState, HoldOutcome, StopReason
from ompl_social.hardware.sim_vehicle import SimVehicle, SimVehicleConfig

BOUNDS = (0.0, 0.0, 6.0, 6.0)
PURSUIT = PursuitConfig(max_speed=0.6, max_yaw_rate=1.5, max_accel=1.5, lookahead=0.5)
#: Short enough for quick fault tests, long enough that a loaded machine's hiccups do not
#: trip a watchdog in a test about another one.
SAFETY = SafetyConfig(mocap_timeout=0.5, planner_timeout=1.0, vehicle_timeout=1.5,
                      hold_after=0.2, loop_timeout=1.0)
GUID_TIMEOUT = 1.0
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

    def start(self, planner, bounds=BOUNDS, safety=SAFETY, on_status=None,
              **bridge_kw) -> Bridge:
        """Run the bridge until it ends by itself or the test stops it."""
        bridge_kw.setdefault("connect_timeout", 60.0)
        return self.launch(Bridge(self.link, self.source, planner, bounds=bounds,
                                  pursuit=PURSUIT, safety=safety, estop=self.estop,
                                  config=BridgeConfig(**bridge_kw), on_status=on_status))

    def close(self) -> None:
        self.stop_bridge(60)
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


def setpoints(msgs, after: float = -math.inf):
    return [m for m in msgs if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"
            and m._timestamp > after]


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


def assert_zero_after(rig: Rig, t_wall: float, n: int = 10) -> None:
    """Wait for ``n`` ticks, then: every setpoint stamped after ``t_wall`` (a moment the
    bridge was already stopped) is zero, and there are at least ``n`` of them."""
    rig.wait_ticks(n)
    late = setpoints(rig.messages(), t_wall)
    assert len(late) >= n and all(m.vx == 0.0 and m.yaw_rate == 0.0 for m in late)


def test_cruise_to_waypoints_through_mavproxy(rig):
    wps = [(2.5, 1.0), (2.5, 2.5), (1.2, 2.5)]
    planner = StraightLinePlanner(wps, tol=0.25)
    ticked: list[float] = []  # wall clock of each tick's status, sent after its setpoint
    rig.start(planner, forward_pose="vision", on_status=lambda _st: ticked.append(time.time()),
              hold_timeout=60.0)
    final = rig.join()
    assert final.state is BridgeState.DONE and final.reason is StopReason.FINISHED, final
    assert final.hold is HoldOutcome.CONFIRMED
    traj = rig.obs.since(0.0)
    for wp in wps:  # passed every waypoint
        assert np.min(np.hypot(traj[:, 1] - wp[0], traj[:, 2] - wp[1])) < 0.3
    assert np.hypot(traj[-1, 1] - 1.2, traj[-1, 2] - 2.5) < 0.35
    assert rig.sim.mode == 4  # left in HOLD
    assert wait_until(lambda: rig.obs.speed(0.3) < STOP_EPS)  # and stopped
    msgs = rig.messages()
    assert_clean_stream(msgs)
    assert (rig.link.vehicle.system, rig.link.vehicle.autopilot) == (1, 3)
    # exactly one setpoint per loop tick (then the stop sequence's zeros), and the pose
    # forwarded on every tick (each had a fresh one: a stale pose is a fault, not "done")
    assert len(setpoints(msgs)) > len(ticked) == rig.ticks > 10
    assert len([m for m in setpoints(msgs) if m._timestamp <= ticked[-1]]) == len(ticked)
    vis = [m for m in msgs if m.get_type() == "VISION_POSITION_ESTIMATE"]
    assert len(vis) == len(ticked)
    # companion heartbeats all along, paced (about 1 Hz), not one per tick
    ours = [m._timestamp for m in msgs if m.get_type() == "HEARTBEAT"
            and m.get_srcComponent() == 191]
    assert len(ours) >= 2 and np.min(np.diff(ours)) > 0.5
    # the mocap pose forwarded to the vehicle in NED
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
        # every answer of the real cruise is a perception (and at sub-goals a plan), which
        # a loaded machine slows down: how fast it answers is not what this test checks
        rig.start(planner, bounds=sc.bounds,
                  safety=dataclasses.replace(SAFETY, planner_timeout=20.0))
        final = rig.join(300.0)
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


def _telemetry(rig: Rig) -> int:
    return sum(1 for m in rig.messages() if m.get_type() == "LOCAL_POSITION_NED")


def test_vehicle_link_lost_vehicle_stops_and_bridge_stops(rig):
    """MAVProxy dies mid-drive: the rover stops on its own (its GUID_TIMEOUT fires); the
    bridge notices the silent vehicle after vehicle_timeout, goes to 'stopped' and keeps
    running without crashing."""
    rig.start(StraightLinePlanner([(5.0, 1.0)]))
    rig.wait_driving()
    t_fault = time.monotonic()
    timeouts = rig.sim.timeouts
    rig.router.kill()
    lat = rig.obs.wait_stopped(t_fault, eps=STOP_EPS)
    assert rig.sim.timeouts > timeouts  # the vehicle's own timeout stopped it
    # the published status (a snapshot per loop tick, what an operator sees), not the
    # bridge's live attribute, which changes a tick before the status says so
    t_stopped = rig.wait_state(BridgeState.STOPPED)
    assert rig.bridge.reason is StopReason.VEHICLE_SILENT
    assert rig.bridge.message == f"vehicle silent for > {SAFETY.vehicle_timeout:g} s"
    assert rig.bridge.status.vehicle_age > SAFETY.vehicle_timeout
    rig.wait_ticks(5)
    assert rig.error is None and rig._thread.is_alive()

    def quiet() -> bool:  # no telemetry from the vehicle over ten ticks
        before = _telemetry(rig)
        rig.wait_ticks(10)
        return _telemetry(rig) == before

    assert _telemetry(rig) > 0 and wait_until(quiet, step=0.2)
    assert_zero_after(rig, t_stopped)  # the tlog goes on: our zero setpoints
    assert_clean_stream(rig.messages())
    print(f"link lost: base stopped {lat:.2f} s after the router died")


def test_stale_mocap_stops_the_base(rig):
    rig.start(StraightLinePlanner([(5.0, 1.0)]))
    rig.wait_driving()
    t_fault, t_wall = time.monotonic(), time.time()
    rig.relay.paused.set()  # mocap goes silent for the bridge
    t_stopped = rig.wait_state(BridgeState.STOPPED)
    assert rig.bridge.reason is StopReason.MOCAP_STALE
    assert rig.bridge.message == f"mocap stale (robot pose > {SAFETY.mocap_timeout:g} s old)"
    assert rig.bridge.status.mocap_age > SAFETY.mocap_timeout
    lat = rig.obs.wait_stopped(t_fault, eps=STOP_EPS)
    assert wait_until(lambda: rig.sim.mode == 4)  # then HOLD
    assert wait_until(lambda: hold_requested(rig.messages(), t_wall), step=0.2)
    assert_zero_after(rig, t_stopped)
    msgs = rig.messages()
    assert any(m.vx > 0.3 for m in setpoints(msgs) if m._timestamp < t_wall)  # it drove
    assert_clean_stream(msgs)
    print(f"stale mocap: base stopped {lat:.2f} s after the stream paused")


BAD = [b"\x00\xff garbage", b'{"t": 1, "bodies": 7}',
       b'{"t": %f, "bodies": [{"name": "robot", "x": NaN, "y": 1, "yaw": 0}]}',
       b'{"t": %f, "bodies": [{"name": "robot", "x": 1e12, "y": 1.0, "yaw": 0.0}]}',
       b'{"t": %f, "bodies": [{"name": "robot", "x": 4.0, "y": 4.0, "yaw": 1.0}]}']


def _bad() -> list[bytes]:
    """One of each bad datagram: garbage, no bodies, NaN, far out, 30 s old."""
    now = time.time()
    return [BAD[0], BAD[1], BAD[2] % now, BAD[3] % now, BAD[4] % (now - 30)]


def test_malformed_and_nan_mocap_are_rejected_and_never_reach_the_wire(rig):
    """Garbage between good frames is counted and ignored (the base keeps driving);
    garbage alone is no pose at all: stale mocap, the base stops."""
    rig.start(StraightLinePlanner([(5.0, 1.0)]))
    rig.wait_driving()
    for _ in range(5):  # each round between good frames
        accepted = rig.bridge.status.accepted
        for b in _bad():
            rig.relay.inject(b)
        assert wait_until(lambda a=accepted: rig.bridge.status.accepted > a)
    assert wait_until(lambda: sum(rig.bridge.status.rejected.values()) >= 25), \
        rig.bridge.status.rejected
    assert rig.bridge.state is BridgeState.DRIVING  # not stopped (a stop is latched)
    rig.wait_driving()
    # now only garbage
    t_fault = time.monotonic()
    rig.relay.paused.set()
    stop_evt = threading.Event()

    def flood() -> None:
        while not stop_evt.is_set():
            for b in _bad():
                rig.relay.inject(b)
            stop_evt.wait(0.02)  # pacing the sender, not a wait of the test

    th = threading.Thread(target=flood, daemon=True)
    th.start()
    try:
        rig.wait_state(BridgeState.STOPPED)
        lat = rig.obs.wait_stopped(t_fault, eps=STOP_EPS)
    finally:
        stop_evt.set()
        th.join()
    assert rig.bridge.reason is StopReason.MOCAP_STALE
    rej = rig.bridge.status.rejected
    assert rej.get("malformed", 0) >= 10 and rej.get("nan", 0) >= 5
    assert rej.get("out_of_range", 0) >= 5 and rej.get("stale", 0) >= 5
    assert_clean_stream(rig.messages())
    print(f"garbage-only mocap: base stopped {lat:.2f} s later; rejected {rej}")


def _last_zero(rig: Rig, n: int) -> bool:
    sps = setpoints(rig.messages())
    return len(sps) >= n and all(m.vx == 0.0 for m in sps[-n:])


def test_setpoint_leaving_the_geofence_is_replaced_by_a_stop(rig):
    """The planner asks for a point outside the map. Each setpoint that would leave the
    fence (within its 1 s horizon) goes out as a stop instead, so the base creeps up to
    the fence and comes to rest inside it; it never crosses the margin."""
    bounds = (0.0, 0.0, 3.5, 6.0)
    rig.start(StraightLinePlanner([(8.0, 1.0)]), bounds=bounds)
    rig.wait_driving()
    assert wait_until(lambda: rig.bridge.fence_stops > 0)
    t_first = time.monotonic()
    lat = rig.obs.wait_stopped(t_first, eps=STOP_EPS)
    # at rest for good: the last ten ticks all refused, and the base does not move
    assert wait_until(lambda: _last_zero(rig, 10), step=0.2)
    rig.obs.wait_still(time.monotonic(), n=15)
    traj = rig.obs.since(0.0)
    assert traj[:, 1].max() < bounds[2] - 0.2  # never crossed the 0.2 m margin
    assert traj[-1, 1] > bounds[2] - 1.0  # and got close to it
    assert rig.bridge.state is BridgeState.DRIVING  # a fence stop is per setpoint, not a fault
    msgs = rig.messages()
    sps = setpoints(msgs)
    # the first refused setpoint: a moving command is followed by an immediate zero
    i = next(i for i, m in enumerate(sps) if m.vx == 0.0 and i > 0 and sps[i - 1].vx > 0.3)
    assert sps[i - 1].vx > 0.3 and sps[i].vx == 0.0
    assert_clean_stream(msgs)
    print(f"geofence: at rest {lat:.2f} s after the first refused setpoint, "
          f"max x {traj[:, 1].max():.2f} (fence {bounds[2] - 0.2})")


def test_udp_emergency_stop_is_latched(rig):
    listener = UdpEStopListener(rig.estop)
    try:
        planner = StraightLinePlanner([(5.0, 1.0)])
        rig.start(planner)
        rig.wait_driving()
        t_fault, t_wall = time.monotonic(), time.time()
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(ESTOP_MESSAGE, ("127.0.0.1", listener.port))
        t_stopped = rig.wait_state(BridgeState.STOPPED)
        assert rig.estop.tripped and rig.bridge.reason is StopReason.ESTOP
        assert rig.bridge.message.startswith("e-stop (udp message from 127.0.0.1:")
        lat = rig.obs.wait_stopped(t_fault, eps=STOP_EPS)
        # the planner keeps answering, yet nothing moves again
        calls = planner.calls
        assert wait_until(lambda: planner.calls > calls + 5)
        rig.obs.wait_still(time.monotonic())
        assert rig.bridge.state is BridgeState.STOPPED
        assert_zero_after(rig, t_stopped)
        assert wait_until(lambda: hold_requested(rig.messages(), t_wall), step=0.2)
        assert wait_until(lambda: rig.sim.mode == 4)
        print(f"e-stop: base stopped {lat:.2f} s after the datagram")
    finally:
        listener.close()


def test_stale_planner_stops_the_base(rig):
    planner = StraightLinePlanner([(5.0, 1.0)])
    rig.start(planner)
    rig.wait_driving()
    t_fault = time.monotonic()
    planner.hang.set()  # the next planner call never returns
    t_stopped = rig.wait_state(BridgeState.STOPPED)
    assert rig.bridge.reason is StopReason.PLANNER_SILENT
    assert rig.bridge.message == f"planner silent for > {SAFETY.planner_timeout:g} s"
    assert rig.bridge.status.planner_age > SAFETY.planner_timeout
    lat = rig.obs.wait_stopped(t_fault, eps=STOP_EPS)
    assert_zero_after(rig, t_stopped)
    assert_clean_stream(rig.messages())
    print(f"stale planner: base stopped {lat:.2f} s after the planner hung "
          f"(planner_timeout {SAFETY.planner_timeout} s)")
