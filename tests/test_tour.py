"""Visit order (Section II.C.3): OR-Tools open tour against brute force."""

from __future__ import annotations

import numpy as np
import pytest

from ompl_social.cruising.tour import brute_force_order, tour_cost, visit_order


def test_zero_and_one_target():
    assert visit_order([0, 0], np.zeros((0, 2))) == []
    assert visit_order([0, 0], [[5.0, 5.0]]) == [0]


def test_collinear_targets_in_order_of_distance():
    assert visit_order([0, 0], [[3, 0], [1, 0], [2, 0], [-1, 0]]) == [3, 1, 2, 0]


@pytest.mark.parametrize("n", range(2, 9))
def test_equals_brute_force_euclidean(n):
    rng = np.random.default_rng(100 + n)
    for _ in range(6):
        robot = rng.uniform(0, 14, 2)
        targets = rng.uniform(0, 14, (n, 2))
        order = visit_order(robot, targets)
        assert sorted(order) == list(range(n))
        best = brute_force_order(robot, targets)
        assert tour_cost(order, robot, targets) == pytest.approx(
            tour_cost(best, robot, targets), abs=1e-2)  # integer mm costs


@pytest.mark.parametrize("n", [3, 5, 8])
def test_equals_brute_force_asymmetric_matrix(n):
    rng = np.random.default_rng(7 * n)
    for _ in range(6):
        costs = rng.uniform(0.5, 10.0, (n + 1, n + 1))
        np.fill_diagonal(costs, 0.0)
        dummy = np.zeros((n, 2))
        order = visit_order([0, 0], dummy, costs=costs)
        best = brute_force_order([0, 0], dummy, costs=costs)
        assert tour_cost(order, [0, 0], dummy, costs) == pytest.approx(
            tour_cost(best, [0, 0], dummy, costs), abs=1e-2)


def test_open_tour_differs_from_closed():
    # returning to the robot is free in an open tour: visit the far cluster last
    robot = [0.0, 0.0]
    targets = [[10.0, 0.0], [1.0, 0.0], [11.0, 0.0]]
    assert visit_order(robot, targets) == [1, 0, 2]


def test_many_targets_is_a_permutation():
    rng = np.random.default_rng(3)
    targets = rng.uniform(0, 14, (15, 2))
    order = visit_order([0, 0], targets, time_limit=0.2)
    assert sorted(order) == list(range(15))
    # never worse than nearest-neighbour from the robot
    nn, at, left = [], np.zeros(2), set(range(15))
    while left:
        j = min(left, key=lambda i: np.hypot(*(targets[i] - at)))
        nn.append(j)
        left.remove(j)
        at = targets[j]
    assert tour_cost(order, [0, 0], targets) <= tour_cost(nn, [0, 0], targets) + 1e-6


def test_bad_cost_matrix_raises():
    with pytest.raises(ValueError, match="shape"):
        visit_order([0, 0], [[1, 1], [2, 2]], costs=np.zeros((2, 2)))
    with pytest.raises(ValueError, match=">= 0"):
        visit_order([0, 0], [[1, 1]], costs=-np.ones((2, 2)))
