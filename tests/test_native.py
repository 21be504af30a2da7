"""The native core (ompl_social._native) against the Python backend: same costs, same
validity, same plans; it loads into the ompl wheel, and its absence is one warning."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from ompl import base as ob
from ompl import geometric as og
from support import plan_outcome, space_information

from ompl_social.objectives.backend import native_module, resolve_backend
from ompl_social.objectives.vmd import VMDObjective
from ompl_social.objectives.vmd_native import NativeVMDObjective
from ompl_social.planning import PlanningScene, plan_path
from ompl_social.planning.query import build_setup
from ompl_social.planning.tiles import LazyCostGrid
from ompl_social.planning.validity_native import NativeMotionValidator, NativeValidityChecker
from ompl_social.scene.analysis import analyse_scene
from ompl_social.scene.loader import load_scenario
from ompl_social.scene.plaza import plaza


def test_the_extension_loads_into_the_ompl_wheel():
    nat = native_module()
    assert nat is not None, "ompl_social._native did not load: rebuild with pip install -e ."
    assert nat.ompl_types_visible()
    assert issubclass(nat.VMDObjective, ob.OptimizationObjective)
    assert issubclass(nat.ValidityChecker, ob.StateValidityChecker)
    assert issubclass(nat.MotionValidator, ob.MotionValidator)
    assert resolve_backend(None) == "native"


def _state(si, x, y):
    s = si.allocState()
    s[0], s[1] = float(x), float(y)
    return s


def _call_sequence(rng, n_batches=60, lo=-0.3, hi=14.3):
    """Edges in RRT*'s call order: p -> x, n_i -> x, x -> n_i (module docstring of vmd)."""
    seq = []
    for _ in range(n_batches):
        x = rng.uniform(lo, hi, 2)
        nbrs = x + rng.normal(scale=0.8, size=(int(rng.integers(1, 8)), 2))
        seq.append((nbrs[0], x))
        seq += [(p, x) for p in nbrs]
        seq += [(x, p) for p in nbrs[1:]]
        seq.append((rng.uniform(lo, hi, 2), rng.uniform(lo, hi, 2)))  # a stray query
    return seq


def _rel(a, b):
    return abs(a - b) / max(1.0, abs(b))


def test_same_edge_costs_as_the_python_objective(default_space):
    sc, an, si, grid = default_space
    py = VMDObjective(si, an.field, an.params, grid=grid)
    nat = NativeVMDObjective(si, an.field, an.params, grid=grid)
    assert not nat.isSymmetric() and nat.stateCost(_state(si, 1, 1)).value() == 0.0
    rng = np.random.default_rng(4)
    seq = _call_sequence(rng)
    for p, q in seq:  # the batch answers of motionCost, in call order, in and off the map
        s1, s2 = _state(si, *p), _state(si, *q)
        assert _rel(nat.motionCost(s1, s2).value(), py.motionCost(s1, s2).value()) <= 1e-9
    for p, q in seq:
        fp, bp = py._pair(*p, *q)
        fn, bn = nat.edge_pair(*p, *q)
        assert _rel(fn, fp) <= 1e-9 and _rel(bn, bp) <= 1e-9
        assert nat.edge_cost(*p, *q) == pytest.approx(py.edge_cost(*p, *q), rel=1e-9)
    path = np.array([[1.0, 1.0], [4.0, 2.5], [7.5, 7.0], [12.0, 11.5]])
    assert nat.path_cost(path) == pytest.approx(py.path_cost(path), rel=1e-12)


def test_same_heuristics_and_goal_handling(default_space):
    sc, an, si, grid = default_space
    goal = (11.0, 9.0, 0.1)
    py = VMDObjective(si, an.field, an.params, grid=grid, goal=goal)
    nat = NativeVMDObjective(si, an.field, an.params, grid=grid, goal=goal)
    assert nat.goal == goal
    rng = np.random.default_rng(5)
    for p, q in rng.uniform(0, 14, size=(200, 2, 2)):
        s1, s2 = _state(si, *p), _state(si, *q)
        assert nat.motionCostHeuristic(s1, s2).value() == py.motionCostHeuristic(s1, s2).value()
        assert (nat.motionCostBestEstimate(s1, s2).value()
                == py.motionCostBestEstimate(s1, s2).value())
    # the goal term moved to OMPL's cost-to-go: the sum is the same admissible bound
    s1, s2 = _state(si, 1, 1), _state(si, 3, 2)
    whole = nat.motionCostHeuristic(s1, s2).value()
    nat.use_cost_to_go(True)
    assert nat.hasCostToGoHeuristic()
    gs = ob.GoalState(si)
    gs.setState(_state(si, goal[0], goal[1]))
    split = nat.motionCostHeuristic(s1, s2).value() + nat.costToGo(s2, gs).value()
    assert split == pytest.approx(whole, rel=1e-12)
    nat.goal = None
    assert nat.goal is None and not nat.hasCostToGoHeuristic()


def test_a_lazy_grid_fills_its_tiles_from_the_native_sums():
    sc = plaza(60, seed=2)
    an = analyse_scene(sc)
    lazy_py = LazyCostGrid.build(an.field.with_tail(1e-3), sc.bounds)
    lazy_nat = LazyCostGrid.build(an.field.with_tail(1e-3), sc.bounds)
    space, si = space_information(sc.bounds)
    py = VMDObjective(si, an.field, an.params, grid=lazy_py)
    nat = NativeVMDObjective(si, an.field, an.params, grid=lazy_nat)
    rng = np.random.default_rng(6)
    for p, q in _call_sequence(rng, 40, sc.bounds[0], sc.bounds[2]):
        s1, s2 = _state(si, *p), _state(si, *q)
        c = nat.motionCost(s1, s2).value()
        assert np.isfinite(c)
        assert _rel(c, py.motionCost(s1, s2).value()) <= 1e-9
    assert nat.fills > 0 and 0 < lazy_nat.tiles_built < 1
    a, bx, by = lazy_nat.native_tables(an.params)
    known = ~np.isnan(a)
    assert known.any() and (~np.isnan(bx) == known).all()
    del py, nat, si, space


def _scene_and_checkers(name, target):
    sc = load_scenario(name)
    an = analyse_scene(sc)
    scene = PlanningScene.from_analysis(an, target=target)
    ss = build_setup(scene, tuple(sc.robot_pose[:2]), tuple(an.oops[target][0].position),
                     backend="python")
    si = ss.getSpaceInformation()
    return sc, scene, ss, si


@pytest.mark.parametrize("name", ["default", "sta6_dyn2"])
def test_same_validity_on_random_states_and_segments(name):
    sc, scene, ss, si = _scene_and_checkers(name, 1)
    assert scene.polygons or name != "default"  # default has a polygon obstacle
    chk = NativeValidityChecker(si, scene)
    mv = NativeMotionValidator(si, scene)
    free = scene.free
    rng = np.random.default_rng(7)
    x0, y0, x1, y1 = scene.bounds
    pts = rng.uniform([x0 - 0.5, y0 - 0.5], [x1 + 0.5, y1 + 0.5], size=(3000, 2))
    n_valid = 0
    for x, y in pts:
        s = _state(si, x, y)
        v = free.is_valid(x, y)
        n_valid += v
        assert chk.isValid(s) == v
        assert chk.clearance(s) == pytest.approx(free.clearance(x, y), rel=1e-12, abs=1e-12)
    assert 0.2 < n_valid / len(pts) < 0.95
    a = rng.uniform([x0, y0], [x1, y1], size=(3000, 2))
    b = a + rng.normal(scale=1.5, size=a.shape)
    n_ok = 0
    for p, q in zip(a, b, strict=True):
        ok = free.segment_valid(*p, *q)
        n_ok += ok
        assert mv.checkMotion(_state(si, *p), _state(si, *q)) == ok
    assert 0.1 < n_ok / len(a) < 0.9
    del chk, mv, ss, si


def test_last_valid_state_of_an_invalid_motion():
    sc, scene, ss, si = _scene_and_checkers("default", 1)
    from ompl_social.planning.validity_native import native_free_space

    space = native_free_space(scene.free)
    rng = np.random.default_rng(8)
    checked = 0
    for p, q in rng.uniform(0.5, 13.5, size=(400, 2, 2)):
        if not scene.free.is_valid(*p) or scene.free.segment_valid(*p, *q):
            continue
        t = space.last_valid_fraction(*p, *q, 0.01)
        assert 0.0 <= t < 1.0
        m = p + t * (q - p)
        assert scene.free.segment_valid(*p, *m)  # the prefix is valid ...
        t2 = min(1.0, t + 0.01 / np.linalg.norm(q - p) + 1e-9)
        assert not scene.free.segment_valid(*p, *(p + t2 * (q - p)))  # ... and maximal
        checked += 1
    assert checked > 20
    del ss, si


@pytest.mark.parametrize(("name", "group", "planner"), [
    ("default", 5, "VMDRRTstar"), ("default", 0, "VMDRRTstar-uninformed"),
    ("fig14", 1, "VMDRRTstar"), ("default", 3, "RRTstar")])
def test_same_plan_given_the_seed_and_the_iteration_budget(name, group, planner):
    sc = load_scenario(name)
    an = analyse_scene(sc)
    scene = PlanningScene.from_analysis(an, target=group)
    py, nat = (plan_outcome(lambda b=b: plan_path(scene, sc.robot_pose[:2], None,
                                                   planner=planner, time=60.0, seed=3,
                                                   iterations=1200, backend=b))
               for b in ("python", "native"))
    assert py == nat  # iterations, vertices, path and cost bit for bit (or the same failure)


def test_a_plaza_plans_the_same_with_its_lazy_grid():
    sc = plaza(100, seed=1)
    an = analyse_scene(sc)
    k = int(np.argmax([np.linalg.norm(c[0].position - sc.robot_pose[:2]) if c else -1
                       for c in an.oops]))
    # the farthest group: 9 of 60 seeds reach it within 600 iterations, so the backends must
    # agree on whatever a seed does, a path or no path, and fill the same tiles either way
    runs, tiles = [], []
    for b in ("python", "native"):
        scene = PlanningScene.from_analysis(an, target=k)  # a fresh lazy grid for each
        runs.append(plan_outcome(lambda b=b, scene=scene: plan_path(
            scene, sc.robot_pose[:2], None, time=60.0, seed=2, iterations=600, backend=b)))
        tiles.append(scene.cost_grid.tiles_built)
        assert 0 < tiles[-1] < 1
    assert runs[0] == runs[1]
    assert tiles[0] == tiles[1]


_QUIET = """
import ompl_social as osoc
for planner in ("BITstar", "VMDRRTstar", "RRTstar"):
    r = osoc.plan("default", "G2", planner=planner, time=0.2, seed=1)
    assert r.status.exact, r.status
print("planned")
"""


def test_library_plans_print_no_nanobind_leaks():
    out = subprocess.run([sys.executable, "-c", _QUIET], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert "planned" in out.stdout
    assert "leaked" not in out.stderr, out.stderr


_FALLBACK = """
import sys, warnings
sys.modules["ompl_social._native"] = None     # as if the extension could not load
warnings.simplefilter("always")
with warnings.catch_warnings(record=True) as caught:
    import ompl_social as osoc
    from ompl_social.objectives.backend import resolve_backend
    r1 = osoc.plan("default", "G1", time=0.2, seed=1, improve_time=0.0)
    r2 = osoc.plan("default", "G2", time=0.2, seed=1, improve_time=0.0, backend="native")
msgs = [str(w.message) for w in caught if "native core" in str(w.message)]
print(resolve_backend(None), resolve_backend("native"), len(msgs), r1.status.exact, r2.status.exact)
print(msgs[0])
"""


def test_without_the_extension_one_warning_and_the_python_backend():
    out = subprocess.run([sys.executable, "-c", _FALLBACK], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    first, msg = out.stdout.strip().splitlines()[-2:]
    assert first == "python python 1 True True"
    assert "Python backend" in msg and "\n" not in msg


def test_unknown_backend_is_a_planning_error():
    from ompl_social.errors import PlanningError

    with pytest.raises(PlanningError, match="accepted: native, python"):
        resolve_backend("gpu")


def test_native_objective_drives_ompl_planners_directly(default_space):
    sc, an, si0, grid = default_space
    ss = og.SimpleSetup(si0.getStateSpace())
    si = ss.getSpaceInformation()
    scene = PlanningScene.from_analysis(an, target=1)
    ss.setStateValidityChecker(NativeValidityChecker(si, scene))
    si.setMotionValidator(NativeMotionValidator(si, scene))
    ss.setStartAndGoalStates(_state(si, *sc.robot_pose[:2]),
                             _state(si, *an.oops[1][0].position), 0.1)
    obj = NativeVMDObjective(si, an.field, an.params, grid=grid)
    ss.setOptimizationObjective(obj)
    p = og.RRTstar(si)
    p.setRange(1.5)
    ss.setPlanner(p)
    assert ss.solve(ob.PlannerTerminationCondition(_after(p, 500)))
    path = ss.getSolutionPath()
    xy = np.array([[path.getState(i)[0], path.getState(i)[1]]
                   for i in range(path.getStateCount())])
    assert path.cost(obj).value() == pytest.approx(obj.path_cost(xy), rel=1e-9)
    ss.clear()
    del p, obj, ss, si


def _after(planner, n):
    return lambda: planner.numIterations() >= n


def test_informed_sampling_reaches_the_native_objective():
    from ompl_social.planning import make_planner

    sc = load_scenario("default")
    an = analyse_scene(sc)
    scene = PlanningScene.from_analysis(an, target=5)
    ss = build_setup(scene, tuple(sc.robot_pose[:2]), tuple(an.oops[5][0].position))
    si = ss.getSpaceInformation()
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    counts = {}
    for name in ("VMDRRTstar", "VMDRRTstar-uninformed"):
        p = make_planner(name, si, scene, backend="native")
        ss.setPlanner(p)
        ss.setup()
        ss.solve(ob.PlannerTerminationCondition(_after(p, 300)))
        assert isinstance(p.objective, NativeVMDObjective)
        assert p.objective.goal == pytest.approx((*an.oops[5][0].position, 0.1))
        counts[name] = p.objective.informed_sampler_allocations
        ss.clear()
        p.release()
    assert counts == {"VMDRRTstar": 1, "VMDRRTstar-uninformed": 0}
    del ss, si


def test_native_clearance_grid_is_the_pythons_bit_for_bit():
    from ompl_social.planning.free_space import GRID_CAP, _disc_clearance_grid

    rng = np.random.default_rng(9)
    for n, side in ((12, 14.0), (200, 35.0)):
        d = np.column_stack([rng.uniform(-1, side + 1, (n, 2)), rng.uniform(0.2, 3.0, n)])
        h = 0.1
        nx = ny = int(np.ceil(side / h))
        gx, gy = np.meshgrid(h * (np.arange(nx) + 0.5), h * (np.arange(ny) + 0.5))
        py = _disc_clearance_grid(tuple(map(tuple, d)), gx, gy, GRID_CAP)
        nat = native_module().disc_clearance_grid(d.ravel(), 0.0, 0.0, h, nx, ny, GRID_CAP)
        np.testing.assert_array_equal(np.asarray(nat), py)
