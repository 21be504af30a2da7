"""Path tracker, clamps and geofence (pure functions)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ompl_social.cruising.pursuit import (
    STOP,
    PursuitConfig,
    PursuitError,
    Setpoint,
    SetpointShaper,
    pure_pursuit,
    unicycle_step,
)
from ompl_social.errors import OmplSocialError
from ompl_social.hardware.errors import BridgeError
from ompl_social.hardware.geofence import Geofence

CFG = PursuitConfig(max_speed=0.5, max_yaw_rate=1.0, max_accel=0.5)


def test_straight_ahead_goes_full_speed_without_turning():
    sp = pure_pursuit(np.array([[0.0, 0.0], [5.0, 0.0]]), (0.0, 0.0, 0.0), CFG)
    assert sp.forward == pytest.approx(0.5)
    assert sp.yaw_rate == pytest.approx(0.0, abs=1e-9)


def test_target_on_the_left_turns_counter_clockwise():
    sp = pure_pursuit(np.array([[0.0, 0.0], [2.0, 2.0]]), (0.0, 0.0, 0.0), CFG)
    assert sp.forward > 0 and sp.yaw_rate > 0


def test_target_behind_turns_in_place():
    sp = pure_pursuit(np.array([[-3.0, 0.1]]), (0.0, 0.0, 0.0), CFG)
    assert sp.forward == 0.0 and sp.yaw_rate == pytest.approx(1.0)


def test_at_goal_empty_or_nan_path_stops():
    assert pure_pursuit(np.array([[0.1, 0.0]]), (0.0, 0.0, 0.0), CFG) == STOP
    assert pure_pursuit(np.zeros((0, 2)), (0.0, 0.0, 0.0), CFG) == STOP
    assert pure_pursuit(np.array([[np.nan, 1.0]]), (0.0, 0.0, 0.0), CFG) == STOP
    assert pure_pursuit(np.array([[1.0, 1.0]]), (0.0, math.nan, 0.0), CFG) == STOP


def test_shaper_limits_acceleration_but_stops_at_once():
    sh = SetpointShaper(CFG)
    first = sh.shape(Setpoint(0.5, 0.0), 0.1)
    assert first.forward == pytest.approx(0.05)  # 0.5 m/s^2 * 0.1 s
    for _ in range(20):
        last = sh.shape(Setpoint(0.5, 0.0), 0.1)
    assert last.forward == pytest.approx(0.5)
    assert sh.stop() == STOP
    assert sh.last == STOP


def test_shaper_turns_nan_into_stop():
    sh = SetpointShaper(CFG)
    sh.shape(Setpoint(0.3, 0.0), 1.0)
    assert sh.shape(Setpoint(math.nan, 0.0), 0.1) == STOP
    assert sh.shape(Setpoint(0.1, math.inf), 0.1) == STOP


@settings(max_examples=200, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True,
                                                                  allow_infinity=True),
       st.floats(1e-3, 1.0))
def test_shaper_output_is_always_finite_and_within_limits(v, w, dt):
    sh = SetpointShaper(CFG)
    for _ in range(3):
        sp = sh.shape(Setpoint(v, w), dt)
        assert math.isfinite(sp.forward) and math.isfinite(sp.yaw_rate)
        assert 0.0 <= sp.forward <= CFG.max_speed
        assert abs(sp.yaw_rate) <= CFG.max_yaw_rate


def test_geofence_refuses_a_setpoint_that_would_leave_and_allows_turning():
    fence = Geofence(bounds=(0.0, 0.0, 4.0, 4.0), margin=0.2, horizon=1.0)
    near_edge = (3.5, 2.0, 0.0)  # 0.3 m from the margin, facing out
    assert not fence.allows(near_edge, Setpoint(0.5, 0.0))
    assert fence.allows(near_edge, Setpoint(0.2, 0.0))  # stays inside over 1 s
    assert fence.allows((3.5, 2.0, math.pi), Setpoint(0.5, 0.0))  # facing in
    assert fence.allows((5.0, 2.0, 0.0), Setpoint(0.0, 1.0))  # outside: turning is fine
    assert not fence.allows((5.0, 2.0, math.pi), Setpoint(0.1, 0.0))  # outside: no driving


def test_configs_validate():
    # the tracker is shared with the simulated cruise: its own error, still a user error
    with pytest.raises(PursuitError, match="max_speed") as exc:
        PursuitConfig(max_speed=-1.0)
    assert isinstance(exc.value, OmplSocialError)
    with pytest.raises(BridgeError, match="bounds"):
        Geofence(bounds=(0.0, 0.0, math.nan, 1.0))
    with pytest.raises(BridgeError, match="no room"):
        Geofence(bounds=(0.0, 0.0, 0.3, 5.0), margin=0.2)


def test_at_the_goal_a_final_heading_turns_in_place_then_stops():
    path = np.array([[0.0, 0.0], [1.0, 0.0]])
    at_goal = (1.0, 0.0, 0.0)
    assert pure_pursuit(path, at_goal, CFG) == STOP  # no heading asked: stop
    sp = pure_pursuit(path, at_goal, CFG, final_heading=math.pi / 2)
    assert sp.forward == 0.0 and 0.0 < sp.yaw_rate <= CFG.max_yaw_rate  # turn left
    sp = pure_pursuit(path, at_goal, CFG, final_heading=-math.pi / 2)
    assert sp.forward == 0.0 and sp.yaw_rate < 0.0  # turn right
    facing = (1.0, 0.0, math.pi / 2 - 0.5 * CFG.heading_tolerance)
    assert pure_pursuit(path, facing, CFG, final_heading=math.pi / 2) == STOP
    # away from the goal the final heading changes nothing
    start = (0.0, 0.0, 0.0)
    assert pure_pursuit(path, start, CFG, final_heading=2.0) == pure_pursuit(path, start, CFG)


ACKERMANN = PursuitConfig(max_speed=0.5, max_yaw_rate=1.0, max_accel=0.5, min_turn_radius=0.8)


def test_default_base_still_turns_on_the_spot_for_a_target_behind():
    sp = pure_pursuit(np.array([[-3.0, 0.1]]), (0.0, 0.0, 0.0), CFG)
    assert sp.forward == 0.0 and sp.yaw_rate > 0


@given(st.floats(-math.pi, math.pi), st.floats(0.3, 5.0))
@settings(max_examples=60, deadline=None)
def test_ackermann_never_turns_tighter_than_its_radius(bearing, dist):
    goal = np.array([[dist * math.cos(bearing), dist * math.sin(bearing)]])
    sp = pure_pursuit(goal, (0.0, 0.0, 0.0), ACKERMANN, final_heading=1.0)
    assert sp.forward > 0.0  # never a turn on the spot
    assert abs(sp.yaw_rate) <= sp.forward / ACKERMANN.min_turn_radius + 1e-9
    shaper = SetpointShaper(ACKERMANN)
    for _ in range(20):
        out = shaper.shape(sp, 0.1)
        assert abs(out.yaw_rate) <= out.forward / ACKERMANN.min_turn_radius + 1e-9


def test_ackermann_reaches_a_goal_behind_it_on_a_circle():
    pose, goal = (0.0, 0.0, 0.0), np.array([[-2.0, 0.5]])
    shaper = SetpointShaper(ACKERMANN)
    for _ in range(600):
        sp = shaper.shape(pure_pursuit(goal, pose, ACKERMANN), 0.1)
        if sp.is_stop:
            break
        pose = unicycle_step(pose, sp, 0.1)
    assert math.hypot(pose[0] + 2.0, pose[1] - 0.5) <= ACKERMANN.goal_tolerance + 1e-6


def test_ackermann_radius_must_be_finite_and_non_negative():
    for bad in (-0.1, math.nan, math.inf):
        with pytest.raises(PursuitError, match="min_turn_radius"):
            PursuitConfig(min_turn_radius=bad)
