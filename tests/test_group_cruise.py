"""Tracked groups in the cruise: on by default, and the simulated world's
Assumption 2 that made fig14 unsafe with them (a walker paused for the robot walked on
into it after the visit)."""

from __future__ import annotations

import numpy as np
import pytest

from ompl_social.cruising import CruiseOptions, CruisePolicy, cruise
from ompl_social.cruising.world import SimWorld
from ompl_social.scene.loader import load_scenario, parse_scenario

#: iteration budgets that find every plan whatever the seed (tests/test_cruise.py: at 400,
#: 2 of 30 seeds of default and 2 of 40 of fig14 gave a group up; a seed's route is not the
#: same on another CPU, so what is asserted must hold for any seed)
REPRO = CruiseOptions(plan_iterations=1500, plan_time=5.0)


def corridor(waypoints, robot=(1.0, 1.0), others=()):
    """One walker on ``waypoints`` (t, x, y) in an empty 12 m room (and ``others``), robot at
    ``robot``."""
    return parse_scenario({
        "name": "corridor", "angle_unit": "deg", "map": {"bounds": [0, 0, 12, 12]},
        "robot": {"x": robot[0], "y": robot[1], "heading": 0, "radius": 0.25},
        "people": [{"id": "w", "x": waypoints[0][1], "y": waypoints[0][2], "heading": 0,
                    "waypoints": [{"t": t, "x": x, "y": y} for t, x, y in waypoints]},
                   *others],
    })


def test_tracking_is_the_default_of_cruise_and_online_loops():
    sc = load_scenario("fig14")
    assert CruiseOptions().track_groups is True
    assert CruisePolicy(sc).tracker is not None
    assert CruisePolicy(sc, options=CruiseOptions(track_groups=False)).tracker is None


def test_a_waiting_walker_pauses_and_keeps_its_walking_velocity():
    sc = corridor([(0, 2.0, 6.0), (10, 10.0, 6.0)])  # 0.8 m/s along +x
    world = SimWorld(sc, CruiseOptions(), np.random.default_rng(0))
    world.advance(1.0, np.array([11.0, 11.0]), None)  # robot far: walks
    _, v = world.state()
    assert v[0] == pytest.approx([0.8, 0.0])
    world.advance(1.0, np.array([4.5, 6.0]), ("w",))  # targeted, robot 1.9 m ahead
    p_paused, v = world.state()
    assert world.paused.tolist() == [True]
    assert v[0] == pytest.approx([0.8, 0.0])  # perceived as the walker it is
    world.advance(1.0, np.array([4.5, 6.0]), ("w",))
    assert world.state()[0][0] == pytest.approx(p_paused[0])


def test_a_walker_who_waited_goes_on_once_the_robot_is_out_of_the_way():
    sc = corridor([(0, 2.0, 6.0), (10, 10.0, 6.0)])
    world = SimWorld(sc, CruiseOptions(), np.random.default_rng(0))
    world.advance(1.0, np.array([4.0, 6.0]), ("w",))  # paused at x = 2, robot 2 m ahead
    x0 = world.state()[0][0, 0]
    # visited: no longer the target, but the robot stands on its line 2 m ahead
    world.advance(1.0, np.array([4.0, 6.0]), None)
    assert world.paused[0] and world.state()[0][0, 0] == x0
    # the robot moves 1 m to the side of the line (more than D_thres + its radius): free
    world.advance(1.0, np.array([4.0, 7.0]), None)
    assert not world.paused[0]
    assert world.state()[0][0, 0] == pytest.approx(x0 + 0.8)
    # a robot behind the walker never holds it
    w2 = SimWorld(sc, CruiseOptions(), np.random.default_rng(0))
    w2.advance(1.0, np.array([1.0, 6.0]), ("w",))
    assert w2.paused[0]
    w2.advance(1.0, np.array([1.0, 6.0]), None)
    assert not w2.paused[0]


def test_someone_who_only_turns_goes_on_when_the_visit_ends():
    sc = corridor([(0, 5.0, 6.0), (5, 5.0, 6.0)])  # stands (no velocity) until t = 5
    world = SimWorld(sc, CruiseOptions(), np.random.default_rng(0))
    world.advance(1.0, np.array([6.0, 6.0]), ("w",))
    assert world.paused[0]
    world.advance(1.0, np.array([6.0, 6.0]), None)
    assert not world.paused[0]


def test_without_assumption_2_nobody_waits():
    sc = corridor([(0, 2.0, 6.0), (10, 10.0, 6.0)])
    world = SimWorld(sc, CruiseOptions(wait_for_robot=False), np.random.default_rng(0))
    world.advance(1.0, np.array([3.0, 6.0]), ("w",))
    assert not world.paused[0]
    assert world.state()[0][0, 0] == pytest.approx(2.8)


#: a walker crossing the room along y = 6 at 0.5 m/s (t = 0 to 20 s), the robot below them
CROSSING = [(0, 1.0, 6.0), (20, 11.0, 6.0)]
#: someone standing 4.5 m to the side of the walker's line, facing it
BESIDE = {"id": "s", "x": 6.0, "y": 10.5, "heading": 270}


def _visit(res, sc, opts):
    """Where the walker and the robot were when the robot visited the walker."""
    (arrival,) = [a for a in res.arrivals if a.visited and a.group == ("w",)]
    k = int(np.argmin(np.abs(res.times - arrival.time)))
    walker, robot = res.people[k, sc.ids.index("w"), :2], res.robot[k, :2]
    # the case under test: a walker's OOP lies ahead of them on their line, so the robot
    # visits them standing in their way, within the distance at which they wait for it
    ahead, lateral = robot[0] - walker[0], abs(robot[1] - walker[1])
    assert 0 < ahead < opts.wait_distance
    assert lateral < sc.robot.radius + sc.params.d_thres
    return walker


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_visited_walker_never_walks_into_the_robot_at_its_oop(seed, monkeypatch):
    """fig14's case (seed 2 once, with tracked groups: 0.30 m), built so that it must happen
    whatever the plans: the robot visits a lone walker at the OOP ahead of them, and they
    wait for it (Assumption 2) while it stands in their way; released when the visit ended,
    as the world did before, they walked on into it."""
    sc = corridor(CROSSING, robot=(10.0, 2.0))
    opts = CruiseOptions(plan_iterations=400, plan_time=5.0, seed=seed, max_time=40.0)
    res = cruise(sc, options=opts)
    assert res.options.track_groups
    assert res.visited == (("w",),)
    walker = _visit(res, sc, opts)
    # nothing else to visit: the robot stays at the OOP, and the walker keeps waiting
    np.testing.assert_allclose(res.people[-1, 0, :2], walker)
    assert res.min_distance >= sc.params.d_thres
    assert res.success
    # the world of the bug: a walker who waited goes on as soon as the visit ends
    monkeypatch.setattr(SimWorld, "_in_way",
                        lambda self, *_: np.zeros(self.n, dtype=bool))
    old = cruise(sc, options=opts)
    assert old.visited == (("w",),)
    assert old.min_distance < sc.params.d_thres


@pytest.mark.parametrize("seed", [0, 1])
def test_a_visited_walker_goes_on_once_the_robot_has_left_their_way(seed):
    """The same walker, and someone beside their line to visit next: the robot leaves the
    walker's line, the walker walks on to the end of their schedule, and nobody comes
    within D_thres of the robot."""
    sc = corridor(CROSSING, robot=(10.0, 2.0), others=[BESIDE])
    opts = CruiseOptions(plan_iterations=400, plan_time=5.0, seed=seed, max_time=40.0)
    res = cruise(sc, options=opts)
    assert res.visited == (("w",), ("s",))
    _visit(res, sc, opts)
    np.testing.assert_allclose(res.people[-1, 0, :2], CROSSING[-1][1:])  # went on to its end
    assert res.min_distance >= sc.params.d_thres
    assert res.success


@pytest.mark.parametrize("name", ["default", "fig14", "sta6_dyn0", "sta6_dyn1", "sta6_dyn2",
                                  "sta10_dyn0"])
def test_built_in_cruises_succeed_with_tracked_groups(name):
    sc = load_scenario(name)
    res = cruise(sc, options=REPRO)
    assert res.options.track_groups
    assert res.success, res.summary()
    assert res.min_distance >= sc.params.d_thres
    assert not res.gaze_entries


def test_motion_is_pending_until_tracked_groups_have_settled():
    from ompl_social.model.group_tracking import TrackingParams

    sc = corridor([(0, 2.0, 6.0), (4, 5.2, 6.0)])  # walks until t = 4, then stands
    settle = TrackingParams().settle_time
    assert settle == pytest.approx(1.5 * np.log(1 / 0.3))
    for track, pending_after in ((True, settle), (False, 0.0)):
        world = SimWorld(sc, CruiseOptions(track_groups=track), np.random.default_rng(0))
        world.advance(4.0 + pending_after - 0.05, np.array([11.0, 1.0]), None)
        assert world.motion_pending()
        world.advance(0.1, np.array([11.0, 1.0]), None)
        assert not world.motion_pending()
