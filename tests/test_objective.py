"""The VMD objective (eqs 20-24, docs/design.md): terms, bounds, grid accuracy, OMPL glue."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_social.model.proxemics import ProxemicsField
from ompl_social.objectives.vmd import VMDObjective
from ompl_social.objectives.vmd_cost import kappa


@pytest.fixture(scope="module")
def setup(default_space):
    sc, an, si, grid = default_space
    obj = VMDObjective(si, an.field, an.params, grid=grid)
    yield sc, an, si, obj
    del obj


def _states(si, a, b):
    s1 = si.allocState()
    s2 = si.allocState()
    s1[0], s1[1] = a
    s2[0], s2[1] = b
    return s1, s2


def _segments(n, seed=0, max_len=4.0):
    rng = np.random.default_rng(seed)
    a = rng.uniform(0.5, 13.5, size=(n, 2))
    d = rng.normal(size=(n, 2))
    d *= (rng.uniform(0.01, max_len, size=n) / np.linalg.norm(d, axis=1))[:, None]
    return a, np.clip(a + d, 0.0, 14.0)


def test_terms_sum_to_motion_cost(setup):
    sc, an, si, obj = setup
    a, b = _segments(200)
    for p, q in zip(a, b, strict=True):
        s1, s2 = _states(si, p, q)
        c = obj.motionCost(s1, s2).value()
        terms = obj.terms(*p, *q)
        assert sum(terms) == pytest.approx(c, rel=1e-9, abs=1e-12)
        assert all(t >= 0 for t in terms)
        assert terms[0] == pytest.approx(an.params.delta_dis * np.linalg.norm(q - p))


def test_heuristics_are_lower_bounds(setup):
    sc, an, si, obj = setup
    a, b = _segments(300, seed=1)
    k = kappa(an.params)
    assert k == pytest.approx(1.0 + 5.0 * 0.25)
    for p, q in zip(a, b, strict=True):
        s1, s2 = _states(si, p, q)
        c = obj.motionCost(s1, s2).value()
        assert obj.motionCostHeuristic(s1, s2).value() <= c + 1e-12
        assert obj.motionCostBestEstimate(s1, s2).value() <= c + 1e-12
        assert obj.lower_bound(*p, *q) <= c + 1e-12


def test_solution_heuristic_with_goal_is_admissible(setup):
    """With a goal, motionCostHeuristic(s1, s2) bounds any s1 -> s2 -> goal-disc cost."""
    sc, an, si, obj = setup
    goal = (9.6, 9.63, 0.1)
    obj.goal = goal
    try:
        a, b = _segments(200, seed=2)
        for p, q in zip(a, b, strict=True):
            s1, s2 = _states(si, p, q)
            h = obj.motionCostHeuristic(s1, s2).value()
            g = np.array(goal[:2])
            to_goal = q + (g - q) * max(0.0, 1 - goal[2] / max(np.linalg.norm(g - q), 1e-12))
            c = obj.edge_cost(*p, *q) + obj.edge_cost(*q, *to_goal)
            assert h <= c + 1e-9
    finally:
        obj.goal = None


def test_direction_term_is_asymmetric(setup):
    sc, an, si, obj = setup
    p, q = np.array([4.5, 5.0]), np.array([6.0, 5.5])
    assert obj.edge_cost(*p, *q) != pytest.approx(obj.edge_cost(*q, *p), rel=1e-3)
    # the symmetric parts agree: dis and mag terms do not depend on the direction
    t1, t2 = obj.terms(*p, *q), obj.terms(*q, *p)
    assert t1[0] == pytest.approx(t2[0])
    assert t1[2] == pytest.approx(t2[2], rel=0.02)
    assert obj.isSymmetric() is False


def test_zero_length_edge_costs_nothing(setup):
    sc, an, si, obj = setup
    assert obj.edge_cost(3.0, 3.0, 3.0, 3.0) == 0.0


def _raw_cost(field, params, p, q, n=4000):
    t = (np.arange(n) + 0.5) / n
    pts = p + t[:, None] * (q - p)
    v = field.at(pts)
    mag = np.hypot(v[:, 0], v[:, 1])
    L = float(np.linalg.norm(q - p))
    d = (q - p) / L
    cos = np.where(mag > 0, (v @ d) / np.where(mag > 0, mag, 1), 0.0)
    return (params.delta_dis * L + params.delta_dir * np.mean(params.w - params.l * cos) * L
            + params.delta_mag * np.mean(np.log1p(mag / params.field_ref)) * L)


def test_grid_cost_matches_raw_field_integral(setup):
    """Away from people (>= 0.7 m, where the robot may go), grid sums ~ exact integrals."""
    sc, an, si, obj = setup
    a, b = _segments(400, seed=3, max_len=3.0)
    people = an.poses[:, :2]
    errs = []
    for p, q in zip(a, b, strict=True):
        t = np.linspace(0, 1, 50)[:, None]
        pts = p + t * (q - p)
        if np.min(np.hypot(*(pts[:, None, :] - people[None]).transpose(2, 0, 1))) < 0.7:
            continue
        raw = _raw_cost(an.field, an.params, p, q)
        errs.append(abs(obj.edge_cost(*p, *q) - raw) / raw)
    assert len(errs) > 100
    assert np.median(errs) < 0.01
    assert np.max(errs) < 0.08


def test_motion_cost_never_evaluates_the_raw_field(setup, monkeypatch):
    sc, an, si, obj = setup

    def boom(*_a, **_k):
        raise AssertionError("raw field evaluated in motionCost")

    monkeypatch.setattr(ProxemicsField, "at", boom)
    monkeypatch.setattr(ProxemicsField, "per_person", boom)
    s1, s2 = _states(si, (1.0, 1.0), (7.0, 8.0))
    assert math.isfinite(obj.motionCost(s1, s2).value())


def test_more_field_costs_more(setup):
    """Walking through a strong field costs more than the same length in a weak one."""
    sc, an, si, obj = setup
    xs, ys, v = an.field.grid(sc.bounds, 0.25)
    mag = np.hypot(v[..., 0], v[..., 1])
    strong = obj.terms(1.2, 3.0, 1.2, 4.0)[2]  # beside G1 (field strong)
    weak = obj.terms(7.5, 1.0, 7.5, 2.0)[2]  # open floor at the bottom
    assert strong > weak > 0
    assert mag.max() > mag.min()


def test_reverse_edge_costs_match_direct_sums(setup):
    """motionCost(b, a) right after motionCost(a, b) (answered from the same samples)."""
    sc, an, si, obj = setup
    a, b = _segments(300, seed=4)
    for p, q in zip(a, b, strict=True):
        s1, s2 = _states(si, p, q)
        fwd = obj.motionCost(s1, s2).value()
        bwd = obj.motionCost(s2, s1).value()
        assert fwd == pytest.approx(sum(obj.terms(*p, *q)), rel=1e-9, abs=1e-12)
        assert bwd == pytest.approx(sum(obj.terms(*q, *p)), rel=1e-9, abs=1e-12)
        assert bwd == pytest.approx(obj.edge_cost(*q, *p), rel=1e-9, abs=1e-12)


def test_edges_leaving_the_grid_use_the_border_cells(setup):
    """Outside the grid's bounds every sample takes the nearest border cell (as terms)."""
    sc, an, si, obj = setup
    # generic coordinates: a sample exactly on a cell border may fall either side of it
    for p, q in (((-1.013, 3.021), (2.017, 3.513)), ((13.011, 12.987), (15.023, 14.519)),
                 ((7.009, -0.513), (7.213, 1.019))):
        s1, s2 = _states(si, p, q)
        c = obj.motionCost(s1, s2).value()
        assert math.isfinite(c)
        assert c == pytest.approx(sum(obj.terms(*p, *q)), rel=1e-9)
        assert obj.motionCost(s2, s1).value() == pytest.approx(sum(obj.terms(*q, *p)),
                                                               rel=1e-9)


def test_rrtstar_call_order_is_answered_exactly(setup):
    """RRT*'s order: C(p -> x), C(n_i -> x) (p again), C(x -> n_i) minus the parent."""
    sc, an, si, obj = setup
    rng = np.random.default_rng(5)
    for _ in range(20):
        x = rng.uniform(2.0, 12.0, size=2)
        nbrs = x + rng.uniform(-1.2, 1.2, size=(8, 2))
        p = nbrs[3]
        calls = [(p, x)] + [(n, x) for n in nbrs]
        calls += [(x, n) for i, n in enumerate(nbrs) if i != 5]  # nbrs[5] is the parent
        calls += [(x, nbrs[5]), (nbrs[0], nbrs[1]), (x, p)]  # out of order: computed
        for a, b in calls:
            s1, s2 = _states(si, a, b)
            assert obj.motionCost(s1, s2).value() == pytest.approx(
                sum(obj.terms(*a, *b)), rel=1e-9, abs=1e-12)
