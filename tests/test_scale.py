"""Crowds at scale: the plaza generator, the truncated field, lazy cost tiles, the clearance
grid, batched OOPs and their reuse give the same answers as the plain computations."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support import plan_outcome

from ompl_social.model.grouping import cluster_groups
from ompl_social.model.observation import oop_residual
from ompl_social.model.params import SocialParams
from ompl_social.model.proxemics import DEFAULT_TAIL, ProxemicsField, cutoff_radius
from ompl_social.objectives.vmd_cost import CostGrid
from ompl_social.planning import plan_path
from ompl_social.planning.free_space import GRID_CAP, clearance_points
from ompl_social.planning.planning_scene import LAZY_TAIL, PlanningScene
from ompl_social.planning.tiles import TILE, LazyCostGrid
from ompl_social.scene.analysis import analyse_scene
from ompl_social.scene.loader import load_scenario
from ompl_social.scene.plaza import PlazaError, plaza, plaza_groups

REPO = Path(__file__).resolve().parents[1]

#: Best OOP of each group at t = 0 (robot's start), as the per-group solver (damped
#: Newton from 60 start points, each distinct root polished by MINPACK's hybrid method)
#: placed them before the groups were solved together; rounded to 0.1 mm.
REFERENCE_OOPS = {
    "default": [(3.0, 1.7181), (9.6, 9.6314), (1.1078, 10.5078), (11.0225, 5.0),
                (5.1278, 6.8617), (12.7309, 10.5755)],
    "fig14": [(3.2, 6.7921), (8.8, 6.9743), (7.4816, 4.5184), (6.6775, 5.0)],
    "sta10_dyn0": [(3.0, 1.7181), (9.6, 9.6314), (1.1078, 10.5078), (11.0225, 5.0),
                   (5.5775, 7.0), (12.8, 11.1775)],
    "sta6_dyn0": [(3.0, 1.7181), (1.1078, 10.5078), (11.0225, 5.0), (9.6, 11.0225)],
    "sta6_dyn1": [(3.0, 1.7181), (1.1078, 10.5078), (11.0225, 5.0), (9.6, 11.0225),
                  (5.1278, 6.8617)],
    "sta6_dyn2": [(3.0, 1.7181), (1.1078, 10.5078), (11.0225, 5.0), (9.6, 11.0225),
                  (5.1278, 6.8617), (12.7309, 10.5755)],
}


# --- plaza ---------------------------------------------------------------------------------

def test_plaza_is_seeded_sized_and_its_groups_are_found():
    sc = plaza(60, seed=4)
    assert len(sc.people) == 60
    assert sc.bounds[2] == pytest.approx(math.sqrt(12 * 60), abs=1e-6)
    np.testing.assert_array_equal(sc.poses(), plaza(60, seed=4).poses())
    assert not np.array_equal(sc.poses(), plaza(60, seed=5).poses())
    p = sc.poses()
    assert np.all((p[:, :2] > 0) & (p[:, :2] < sc.bounds[2]))
    labels = cluster_groups(p, sc.params, velocities=sc.velocities())
    assert labels.max() + 1 == len(plaza_groups(60, seed=4))
    assert min(np.hypot(*(p[:, :2] - sc.robot_pose[:2]).T)) > 2.0


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "10"])
def test_plaza_rejects_bad_sizes(bad):
    with pytest.raises(PlazaError, match="number of people"):
        plaza(bad)


def test_plaza_rejects_bad_density():
    with pytest.raises(PlazaError, match="area_per_person"):
        plaza(10, area_per_person=float("nan"))


# --- truncated field -----------------------------------------------------------------------

def test_cutoff_radius_bounds_one_persons_field():
    params = SocialParams()
    R = cutoff_radius(params, 1e-3)
    f = ProxemicsField([[0.0, 0.0, 0.3]], params)
    ang = np.linspace(0, 2 * np.pi, 360)
    ring = np.stack([R * np.cos(ang), R * np.sin(ang)], axis=1)
    on_circle = f.magnitude(params.personal_radius * ring / R).max()
    assert f.magnitude(ring).max() <= 1e-3 * on_circle * (1 + 1e-9)
    assert f.magnitude(ring).max() >= 0.99e-3 * on_circle  # the bound is tight on the axis
    with pytest.raises(ValueError, match="tail"):
        cutoff_radius(params, 0.0)


@pytest.mark.parametrize("seed", range(4))
def test_truncated_field_within_its_bound_of_the_full_sum(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(20, 80))
    side = float(rng.uniform(15, 40))
    poses = np.column_stack([rng.uniform(0, side, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    pts = rng.uniform(-2, side + 2, (3000, 2))
    full = ProxemicsField(poses).at(pts)
    for tail in (1e-3, 1e-4):
        f = ProxemicsField(poses, tail=tail)
        err = np.hypot(*(f.at(pts) - full).T)
        dist = np.hypot(pts[:, None, 0] - poses[None, :, 0], pts[:, None, 1] - poses[None, :, 1])
        n_far = (dist > f.cutoff).sum(axis=1)
        assert np.all(err <= n_far * f.tail_bound + 1e-12)
        assert np.all(err[n_far == 0] == 0.0)  # nobody cut off: the same sum, bit for bit
        assert err.max() > 0  # and something was cut off somewhere


def test_default_tail_leaves_builtin_fields_unchanged():
    sc = load_scenario("default")
    p = sc.poses()
    xs, ys = np.meshgrid(np.linspace(0, 14, 60), np.linspace(0, 14, 60))
    pts = np.stack([xs.ravel(), ys.ravel()], axis=1)
    assert cutoff_radius(sc.params, DEFAULT_TAIL) > math.hypot(14, 14)
    np.testing.assert_array_equal(ProxemicsField(p, tail=DEFAULT_TAIL).at(pts),
                                  ProxemicsField(p).per_person(pts).sum(axis=0))


# --- lazy cost tiles and the clearance grid ------------------------------------------------

def test_lazy_cost_grid_fills_only_what_is_reached_with_the_same_values():
    sc = plaza(40, seed=1)
    an = analyse_scene(sc)
    eager = CostGrid.build(an.field, sc.bounds)
    lazy = LazyCostGrid.build(an.field, sc.bounds)
    stride, pa, pz = lazy.padded_tables(sc.params)
    assert lazy.tiles_built == 0.0 and all(math.isnan(v) for v in pa[:50])
    lazy.ensure(1.0, 1.0, 2.0, 2.0)
    assert 0.0 < lazy.tiles_built < 0.5
    k = TILE // 2
    assert lazy.g[k * lazy.nx + k] == eager.g[k * eager.nx + k]
    lazy.ensure(-1.0, -1.0, 1e3, 1e3)
    assert lazy.complete
    assert lazy.ux == eager.ux and lazy.uy == eager.uy and lazy.g == eager.g
    assert (stride, pa, pz) == eager.padded_tables(sc.params)
    assert lazy.scaled_tables(sc.params) == eager.scaled_tables(sc.params)


def test_lazy_grid_plans_the_same_path():
    sc = plaza(40, seed=1)
    an = analyse_scene(sc)
    k = next(i for i, c in enumerate(an.oops) if c)
    start = sc.robot_pose[:2]
    whole = CostGrid.build(an.field.with_tail(LAZY_TAIL), sc.bounds)
    eager = PlanningScene.from_analysis(an, target=k, cost_grid=whole)
    lazy = PlanningScene.from_analysis(an, target=k)
    assert isinstance(lazy.cost_grid, LazyCostGrid) and not lazy.cost_grid.complete
    assert lazy.cost_grid.vfield is not None and lazy.cost_grid.vfield.tail == LAZY_TAIL
    # the same path and cost bit for bit, or the same failure (2 of 60 seeds find no path in
    # 400 iterations: what the grids must share is whatever the seed does)
    a, b = (plan_outcome(lambda s=s: plan_path(s, start, None, time=30.0, seed=3,
                                               iterations=400)) for s in (eager, lazy))
    assert a == b
    assert lazy.cost_grid.tiles_built < 1.0 or lazy.cost_grid.complete


def test_builtin_scenes_get_a_lazy_grid_of_the_analysis_field_itself():
    an = analyse_scene(load_scenario("default"))
    grid = PlanningScene.from_analysis(an).cost_grid
    assert isinstance(grid, LazyCostGrid) and grid.vfield is an.field  # not truncated more
    grid.ensure(*an.scenario.bounds)
    assert grid.complete
    assert grid.g == CostGrid.build(ProxemicsField(an.poses), an.scenario.bounds).g


@pytest.mark.parametrize(("name", "group", "backend"), [
    ("default", 5, "native"), ("default", 2, "python"), ("fig14", 1, "native")])
def test_builtin_scenes_plan_the_same_path_on_the_lazy_grid(name, group, backend):
    sc = load_scenario(name)
    an = analyse_scene(sc)
    eager = PlanningScene.from_analysis(an, target=group,
                                        cost_grid=CostGrid.build(an.field, sc.bounds))
    lazy = PlanningScene.from_analysis(an, target=group)
    # path, cost and vertices bit for bit, or the same failure (default's G3 is not reached by
    # 14 of 40 seeds in 800 iterations)
    a, b = (plan_outcome(lambda s=s: plan_path(s, sc.robot_pose[:2], None, time=30.0, seed=3,
                                               iterations=800, backend=backend))
            for s in (eager, lazy))
    assert a == b


def test_clearance_grid_is_a_lower_bound_exact_below_its_cap():
    sc = plaza(60, seed=2)
    an = analyse_scene(sc)
    scene = PlanningScene.from_analysis(an, target=0)
    free = scene.free
    h = free.clear_res
    gx, gy = np.meshgrid(free.bounds[0] + h * (np.arange(free.nx) + 0.5),
                         free.bounds[1] + h * (np.arange(free.ny) + 0.5))
    centres = np.stack([gx.ravel(), gy.ravel()], axis=1)
    exact = clearance_points(free.bounds, free.robot_radius, free.discs, free.polygons,
                             centres)
    grid = np.asarray(free.clear)
    assert np.all(grid <= exact + 1e-12)
    low = exact < GRID_CAP
    np.testing.assert_allclose(grid[low], exact[low], atol=1e-12)
    assert low.mean() < 1.0  # the cap was reached somewhere


# --- OOPs -----------------------------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(REFERENCE_OOPS))
def test_builtin_oops_are_where_the_per_group_solver_put_them(name):
    an = analyse_scene(load_scenario(name))
    best = [tuple(c[0].position) if c else None for c in an.oops]
    assert len(best) == len(REFERENCE_OOPS[name])
    for got, ref in zip(best, REFERENCE_OOPS[name], strict=True):
        assert got is not None and math.dist(got, ref) < 1e-3  # 1 mm (the rounding: 0.1 mm)


def test_batched_roots_solve_eq13_on_a_plaza():
    sc = plaza(80, seed=6)
    an = analyse_scene(sc)
    p = sc.poses()
    assert sum(1 for c in an.oops if c) >= 0.8 * an.n_groups
    for k, cands in enumerate(an.oops):
        n = len(an.members(k))
        amp = abs(sc.params.beta * np.exp(-n) / n)
        for c in cands:
            r = oop_residual(c.position, p[an.members(k)], sc.params)
            assert np.hypot(*r) <= 1e-6 * amp


def test_reperception_reuses_unmoved_groups():
    sc = plaza(60, seed=3)
    a = analyse_scene(sc)
    again = analyse_scene(sc, previous=a)
    assert again.reused == a.n_groups
    moved = sc.poses().copy()
    moved[0, :2] += 0.2
    b = analyse_scene(sc, poses=moved, previous=a)
    fresh = analyse_scene(sc, poses=moved)
    assert 0 < b.reused < b.n_groups
    for x, y in zip(b.oops, fresh.oops, strict=True):
        assert [c.position.tolist() for c in x] == [c.position.tolist() for c in y]
    tol = analyse_scene(sc, poses=moved, previous=a, reuse_tol=0.5)
    assert tol.reused == a.n_groups


# --- the benchmark script ------------------------------------------------------------------

def test_scale_benchmark_prints_its_table():
    run = subprocess.run([sys.executable, str(REPO / "benchmarks" / "scale.py"), "10",
                          "--time", "0.05", "--repeats", "1", "--no-street"],
                         capture_output=True, text=True, timeout=300, check=True)
    rows = [line for line in run.stdout.splitlines() if line.startswith("| plaza10 |")]
    assert rows and "ms" in rows[-1]
    assert "nanobind" not in run.stdout + run.stderr


def test_a_segment_fills_the_tiles_its_sums_read_and_fewer_than_its_box():
    from ompl_social.objectives.vmd_cost import edge_pair

    sc = plaza(100, seed=3)
    an = analyse_scene(sc)
    params = an.params
    rng = np.random.default_rng(11)
    x0, y0, x1, y1 = sc.bounds
    fewer = 0
    for _ in range(30):
        grid = LazyCostGrid.build(an.field.with_tail(LAZY_TAIL), sc.bounds)
        p = rng.uniform([x0 - 2, y0 - 2], [x1 + 2, y1 + 2], size=(2, 2))
        grid.ensure_segment(*p[0], *p[1])
        built = grid.tiles_built
        a, bx, by = grid.scaled_tables(params)
        stride, pa, pz = grid.padded_tables(params)
        todo = set(grid._todo)
        grid._todo.clear()  # sum without filling anything more
        fwd, bwd = edge_pair(grid, a, bx, by, stride, pa, pz, 10.0, *p[0], *p[1])
        grid._todo.update(todo)
        assert math.isfinite(fwd) and math.isfinite(bwd)
        box = LazyCostGrid.build(an.field.with_tail(LAZY_TAIL), sc.bounds)
        box.ensure(*p[0], *p[1])
        assert built <= box.tiles_built + 4 / 121  # a cell's margin can reach a next tile
        fewer += built < box.tiles_built
    assert fewer > 10
