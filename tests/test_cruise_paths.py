"""Simplified and warm-started re-plans of the cruise, real OMPL."""

from __future__ import annotations

import json

import numpy as np
import pytest
from support import run_cli

from ompl_social.cruising import CruiseOptions, ScenePlanner, cruise
from ompl_social.cruising.path_planner import planner_from_options, warm_start_path
from ompl_social.planning import PlanningScene, VMDCostModel
from ompl_social.scene.analysis import analyse_scene
from ompl_social.scene.loader import load_scenario

#: an iteration budget (not time: the same plans on a busy machine) that reaches G6 whatever
#: the seed: at 400 iterations 4 of 40 seeds found no path, at 1500 none of 150
BUDGET = {"iterations": 1500}
#: the budget of a converged first plan (the rest of which a warm start offers)
CONVERGED = {"iterations": 6000}
TARGET = 5  # G6 of `default`, across the map from the robot


@pytest.fixture(scope="module")
def default_query():
    sc = load_scenario("default")
    an = analyse_scene(sc)
    goal = an.oops[TARGET][0].position.copy()
    return an, sc.robot_pose[:2].copy(), goal


def _cost(an, path):
    return VMDCostModel.for_scene(PlanningScene.from_analysis(an, TARGET)).path_cost(path)


def _valid(an, path):
    scene = PlanningScene.from_analysis(an, TARGET)
    return all(scene.segment_valid(*a, *b) for a, b in zip(path[:-1], path[1:], strict=True))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_simplified_paths_are_valid_and_no_costlier(default_query, seed):
    an, start, goal = default_query
    plain = ScenePlanner(time=5.0, **BUDGET)(an, start, goal, seed, TARGET)
    simp = ScenePlanner(time=5.0, simplify=True, **BUDGET)(an, start, goal, seed, TARGET)
    assert _valid(an, simp.path)
    np.testing.assert_allclose(simp.path[0], start)
    np.testing.assert_allclose(simp.path[-1], goal)
    assert _cost(an, simp.path) <= _cost(an, plain.path) + 1e-9
    assert not np.array_equal(simp.path, plain.path)  # it did something on this query


def test_simplify_and_warm_start_apply_to_vmd_planners_only():
    assert not ScenePlanner("RRTstar", simplify=True, warm_start=True).simplify
    assert not ScenePlanner("RRTstar", simplify=True, warm_start=True).warm_start
    p = ScenePlanner("vmdrrtstar", simplify=True, warm_start=True)
    assert p.simplify and p.warm_start


@pytest.mark.parametrize("seed", [1, 4])
def test_warm_start_never_returns_a_costlier_path(default_query, seed):
    an, start, goal = default_query
    # a converged first plan, then re-plans with the cruise's rougher budget: the rest of the
    # first path is then the cheaper one (4 re-plans of 4 kept it for each of 30 seeds; with
    # one budget for both, 600 iterations, seed 17 kept it 0 times and 6 of 30 seeds had a
    # re-plan that found no path)
    warm = ScenePlanner(time=5.0, warm_start=True, **CONVERGED)
    first = warm(an, start, goal, seed, TARGET)
    warm.plan_kw.update(BUDGET)
    # re-plan from a point 1.9 m along the first path, as the cruise does at a sub-goal
    seg = np.hypot(*np.diff(first.path, axis=0).T)
    i = int(np.searchsorted(np.cumsum(seg), 1.9))
    here = first.path[i] + 0.5 * (first.path[i + 1] - first.path[i])
    for s in range(seed + 10, seed + 14):  # fresh plans of different quality
        fresh = ScenePlanner(time=5.0, **BUDGET)(an, here, goal, s, TARGET)
        kept = warm.warm_kept
        got = warm(an, here, goal, s, TARGET)
        assert _valid(an, got.path)
        np.testing.assert_allclose(got.path[0], here)
        np.testing.assert_allclose(got.path[-1], goal)
        assert _cost(an, got.path) <= _cost(an, fresh.path) + 1e-9
        if warm.warm_kept > kept:  # the previous path's rest: its cost is the reported one
            assert got.cost == pytest.approx(_cost(an, got.path), rel=1e-9)
    assert warm.warm_kept >= 1  # the rest of the converged path won


def test_warm_start_ignores_other_goals_and_far_starts(default_query):
    an, start, goal = default_query
    warm = ScenePlanner(time=5.0, warm_start=True, **BUDGET)
    warm(an, start, goal, 1, TARGET)
    other = an.oops[0][0].position.copy()
    warm(an, start, other, 2, 0)  # another target: nothing to warm-start from
    assert warm.warm_kept == 0
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    assert warm_start_path(path, np.array([1.0, 1.0])) is None  # 1 m off the path
    np.testing.assert_allclose(warm_start_path(path, np.array([1.0, 0.1])),
                               [[1.0, 0.1], [1.0, 0.0], [2.0, 0.0], [2.0, 2.0]])
    np.testing.assert_allclose(warm_start_path(path, np.array([2.0, 0.0])),
                               [[2.0, 0.0], [2.0, 2.0]])
    assert warm_start_path(path, np.array([2.0, 2.0])) is None  # nothing left


def test_cruise_with_simplify_and_warm_start_succeeds_on_default():
    # 1500 iterations: at 400, seed 2 gave G3 up after three failed plans (none of 20 seeds
    # at 1500), and a seed's route differs with the machine's rounding
    opts = CruiseOptions(seed=1, plan_iterations=1500, plan_time=5.0, simplify=True)
    assert opts.warm_start  # on by default
    planner = planner_from_options(opts)
    assert planner.simplify and planner.warm_start
    res = cruise(load_scenario("default"), options=opts, planner=planner)
    assert res.success, res.failures
    assert len(res.visited) == 6
    assert not res.gaze_entries
    assert planner.warm_kept >= 1  # the previous path's rest was used at least once


@pytest.mark.parametrize("field", ["simplify", "warm_start"])
def test_options_reject_non_booleans(field):
    with pytest.raises(ValueError, match=f"CruiseOptions.{field} must be true or false"):
        CruiseOptions(**{field: "yes"})


@pytest.mark.parametrize("flags, expected", [
    ((), {"track_groups": True, "simplify": False, "warm_start": True}),
    (("--frame-groups", "--simplify", "--no-warm-start"),
     {"track_groups": False, "simplify": True, "warm_start": False}),
])
def test_cruise_cli_flags_reach_the_options(tmp_path, flags, expected):
    out = tmp_path / "run.json"
    # exit 0 is a successful cruise: 1500 iterations find every plan (at 300, 1 of 20 seeds
    # gave a group up, with either set of flags)
    p = run_cli("cruise", "sta6_dyn0", "--iterations", "1500", *flags, "--json", str(out))
    assert p.returncode == 0, p.stderr
    opts = json.loads(out.read_text())["options"]
    assert {k: opts[k] for k in expected} == expected
