"""Narrow and trapped places (the paper's "further work"): the built-in `corridor` and
`doorway`, and a pair standing across the corridor (tests/data/corridor_blocked.yaml)
whose space seals the only way on: no plan cuts through it, the cruise waits while the
pair stands there, goes on when it has left, and ends with a stated reason when nobody
will move."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from ompl_social.cruising import (
    CommandKind,
    CruiseOptions,
    EndReason,
    FailureKind,
    OnlineCruise,
    cruise,
)
from ompl_social.cruising.blocking import Reachability
from ompl_social.cruising.path_planner import relax_gaze
from ompl_social.errors import PlanningError
from ompl_social.experiments.audit import path_violations
from ompl_social.planning import PlanningScene, plan_path
from ompl_social.scene.analysis import analyse_scene
from ompl_social.scene.loader import load_scenario, parse_scenario

BLOCKED = Path(__file__).parent / "data" / "corridor_blocked.yaml"
#: iteration budgets: a plan or cruise does not depend on the load (assertions are
#: properties that hold for every seed, not one machine's route)
ITERATIONS = 1500
REPRO = CruiseOptions(plan_iterations=400, plan_time=5.0)


# --- the built-in narrow scenes -------------------------------------------------------------

@pytest.mark.parametrize("name, group, seed", [("corridor", 1, 0), ("corridor", 1, 1),
                                               ("corridor", 1, 2), ("doorway", 0, 0),
                                               ("doorway", 1, 1), ("doorway", 1, 2)])
def test_vmd_rrt_star_finds_a_valid_way_through(name, group, seed):
    sc = load_scenario(name)
    an = analyse_scene(sc)
    scene = PlanningScene.from_analysis(an, target=group)
    res = plan_path(scene, sc.robot_pose[:2], planner="VMDRRTstar", time=60.0, seed=seed,
                    iterations=ITERATIONS)
    assert res.status.exact
    assert path_violations(an, group, res.path) == []
    assert res.gaze_length == 0.0
    wall_x = 8.0 if name == "corridor" else 7.0   # the path goes through the narrow part
    i = int(np.argmax(res.path[:, 0] > wall_x))
    assert i > 0 and res.path[-1, 0] > wall_x


def test_corridor_pair_has_no_oop_and_the_way_past_it_is_narrow():
    an = analyse_scene(load_scenario("corridor"))
    assert an.labels.tolist() == [0, 0, 1, 1] and an.oops[0] == []  # roots inside the walls
    scene = PlanningScene.from_analysis(an, target=1)
    xs, ys = np.meshgrid(np.linspace(7.0, 9.0, 41), np.linspace(2.2, 3.8, 321))
    free = scene.clearance_many(np.stack([xs.ravel(), ys.ravel()], axis=1)) >= 0
    width = free.reshape(xs.shape).sum(axis=0) * (ys[1, 0] - ys[0, 0])
    # the robot's centre passes in a band 0.25 m wide beside each person
    assert 0.2 < width.min() < 0.3


@pytest.mark.parametrize("name, visits", [("corridor", [("c", "d")]),
                                          ("doorway", [("t1", "t2", "t3"), ("s1", "s2")])])
def test_narrow_scenes_cruise_successfully(name, visits):
    res = cruise(load_scenario(name), options=REPRO)
    assert res.success, res.summary()
    assert sorted(res.visited) == sorted(visits)
    assert not any(f.kind is FailureKind.BLOCKED for f in res.failures)


# --- a pair across the corridor ---------------------------------------------------------------

@pytest.fixture(scope="module")
def blocked():
    sc = load_scenario(BLOCKED)
    an = analyse_scene(sc)
    west = an.oops[0][0].position   # the pair's OOP on the robot's side
    assert west[0] < 7.0
    return sc, an, west


def test_no_plan_cuts_between_the_pair(blocked):
    sc, an, west = blocked
    goal = an.oops[1][0].position          # the far pair's OOP, beyond the corridor
    for every in (False, True):            # the planner's two tries (cruising.policy._plan)
        relaxed = relax_gaze(an, west, sc.robot.radius, 1, every=every)
        reach = Reachability(relaxed, 1, west)
        assert reach.sealed(goal)          # a grid proof: no path exists at all
        assert reach.opened_by(goal) == (0,)   # but one does without the pair's space
        scene = PlanningScene.from_analysis(relaxed, target=1)
        with pytest.raises(PlanningError):
            plan_path(scene, west, goal, time=60.0, seed=0, iterations=3000)
    # with the pair gone the same query plans
    gone = dataclasses.replace(sc, people=sc.people[2:])
    an2 = analyse_scene(gone)
    assert not Reachability(an2, 0, west).sealed(goal)
    res = plan_path(PlanningScene.from_analysis(an2, target=0), west, goal, time=60.0,
                    seed=0, iterations=ITERATIONS)
    assert res.status.exact


def test_reachability_of_open_and_walled_off_goals():
    open_room = parse_scenario({
        "name": "room", "map": {"bounds": [0, 0, 8, 8]},
        "obstacles": [{"polygon": [[5, 5], [7.5, 5], [7.5, 7.5], [5, 7.5]]}],
        "robot": {"x": 1, "y": 1}, "people": [{"id": "p", "x": 2, "y": 6, "heading": 0}]})
    an = analyse_scene(open_room)
    reach = Reachability(an, 0, (1.0, 1.0))
    assert not reach.sealed(an.oops[0][0].position)
    assert reach.sealed((6.2, 6.2))          # inside the obstacle: walled off by no group
    assert reach.opened_by((6.2, 6.2)) == ()
    assert reach.blockers([np.array([6.2, 6.2])]) == ()


def test_cruise_waits_for_the_pair_then_goes_on(blocked):
    sc, _, west = blocked
    res = cruise(sc, options=REPRO)
    assert res.success, res.summary()
    assert [tuple(v) for v in res.visited] == [("a", "b"), ("c", "d")]
    waits = [f for f in res.failures if f.kind is FailureKind.BLOCKED]
    assert len(waits) == 1 and waits[0].group == ("c", "d") and "a+b" in waits[0].message
    # stands at the pair's OOP while they talk, passes only once they have left
    before = res.times < 20.0
    assert res.robot[before, 0].max() < west[0] + 0.05
    arrival = next(a for a in res.arrivals if a.group == ("c", "d"))
    assert arrival.time > 27.0 and arrival.visited
    assert not res.gaze_entries and res.min_distance >= res.d_thres


def test_cruise_ends_blocked_when_the_pair_stays(blocked):
    sc, _, west = blocked
    staying = dataclasses.replace(sc, people=tuple(dataclasses.replace(p, waypoints=())
                                                   for p in sc.people))
    res = cruise(staying, options=REPRO)
    assert res.end_reason is EndReason.BLOCKED and not res.success
    assert ("c", "d") not in res.visited
    assert res.robot[:, 0].max() < west[0] + 0.05
    assert any(f.kind is FailureKind.BLOCKED for f in res.failures)
    assert res.summary()["end_reason"] == "blocked"


def test_live_policy_waits_then_gives_up_with_the_reason(blocked):
    sc, _, west = blocked
    live = OnlineCruise(sc, options=REPRO, block_patience=4.0)
    people = sc.poses(0.0)              # the pair stays: a live loop cannot know it will
    robot = np.array([west[0], west[1], 0.0])
    kinds = []
    for t in np.arange(0.0, 12.0, 0.5):
        cmd = live.step(robot, people, float(t))
        kinds.append(cmd.kind)
        if cmd.kind is CommandKind.WAIT and cmd.blocked_by:
            assert cmd.blocked_by == (("a", "b"),) and cmd.target == ("c", "d")
    assert ("a", "b") in live.visited
    assert CommandKind.WAIT in kinds and kinds[-1] is CommandKind.IDLE
    gave_up = [f for f in live.failures if f.kind is FailureKind.GIVEN_UP]
    assert len(gave_up) == 1 and "a+b" in gave_up[0].message
    assert gave_up[0].time - next(f.time for f in live.failures
                                  if f.kind is FailureKind.BLOCKED) >= 4.0
    assert not any(p.solved and p.target == ("c", "d") for p in live.plans)
    assert math.isfinite(live.plans[-1].planning_time)
