"""Visit order among groups: the open travelling-salesman tour of Section II.C.3.

The robot starts at its position and visits every target (each group's OOP) once, without
returning. OR-Tools routing solves closed tours from a depot, so a dummy depot is added
whose arcs cost nothing: leaving it for the robot's node and returning to it from the last
target, which makes the closed tour over {dummy, robot, targets} an open path from the
robot (docs/design.md, "Tour and cruise").

References
----------
Mu et al., Section II.C.3 ("determining the cruising sequence among groups ... can be
solved within TSP solver").
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["visit_order", "tour_cost", "brute_force_order"]

#: Costs are scaled to integers (OR-Tools arcs are int64): 1000 per metre, i.e. mm.
COST_SCALE = 1000.0


def _cost_matrix(robot_xy: ArrayLike, targets: ArrayLike,
                 costs: ArrayLike | None) -> NDArray[np.float64]:
    """(n+1, n+1) matrix over [robot, targets...]: Euclidean unless ``costs`` is given."""
    t = np.asarray(targets, dtype=float).reshape(-1, 2)
    n = len(t)
    if costs is not None:
        c = np.asarray(costs, dtype=float)
        if c.shape != (n + 1, n + 1):
            raise ValueError(f"costs must have shape ({n + 1}, {n + 1}) over [robot, targets], "
                             f"got {c.shape}")
        if not np.all(np.isfinite(c)) or np.any(c < 0):
            raise ValueError("costs must be finite and >= 0")
        return c
    pts: NDArray[np.float64] = np.vstack([np.asarray(robot_xy, dtype=float).reshape(1, 2), t])
    dist: NDArray[np.float64] = np.hypot(pts[:, None, 0] - pts[None, :, 0],
                                         pts[:, None, 1] - pts[None, :, 1])
    return dist


def tour_cost(order: ArrayLike, robot_xy: ArrayLike, targets: ArrayLike,
              costs: ArrayLike | None = None) -> float:
    """Cost of visiting ``targets`` in ``order`` (indices into targets) from the robot."""
    c = _cost_matrix(robot_xy, targets, costs)
    nodes = [0] + [int(i) + 1 for i in np.asarray(order, dtype=np.int64).reshape(-1)]
    return float(sum(c[a, b] for a, b in itertools.pairwise(nodes)))


def brute_force_order(robot_xy: ArrayLike, targets: ArrayLike,
                      costs: ArrayLike | None = None) -> list[int]:
    """Optimal open tour by enumerating every permutation (for tests; n <= 9)."""
    n = len(np.asarray(targets, dtype=float).reshape(-1, 2))
    if n > 9:
        raise ValueError(f"brute force is for n <= 9 targets, got {n}")
    c = _cost_matrix(robot_xy, targets, costs)
    best, best_cost = [], math.inf
    for perm in itertools.permutations(range(n)):
        nodes = (0,) + tuple(i + 1 for i in perm)
        cost = sum(c[a, b] for a, b in itertools.pairwise(nodes))
        if cost < best_cost - 1e-12:
            best, best_cost = list(perm), cost
    return best


def visit_order(robot_xy: ArrayLike, targets: ArrayLike, costs: ArrayLike | None = None,
                time_limit: float = 1.0) -> list[int]:
    """Order in which to visit ``targets`` from ``robot_xy``: an open TSP tour.

    Parameters
    ----------
    robot_xy : array_like of shape (2,)
        Robot position (m).
    targets : array_like of shape (n, 2)
        Target positions (e.g. each group's OOP).
    costs : array_like of shape (n+1, n+1), optional
        Travel costs over the nodes [robot, target 0, ..., target n-1] (row = from), e.g.
        planned path costs; need not be symmetric. Euclidean distances by default.
    time_limit : float
        Seconds the OR-Tools guided local search may use for n > 8 targets; up to 8
        targets a complete depth-first search returns the optimum (a few ms to ~50 ms).

    Returns
    -------
    list of int
        A permutation of ``range(n)``: the visit order.

    Notes
    -----
    Costs are scaled to integer millimetres (:data:`COST_SCALE`). OR-Tools routing starts
    from the path-cheapest-arc solution and improves it with guided local search; with
    the zero-cost dummy depot the tour is open.

    Examples
    --------
    >>> visit_order([0, 0], [[3, 0], [1, 0], [2, 0]])
    [1, 2, 0]
    >>> visit_order([0, 0], [])
    []
    """
    t = np.asarray(targets, dtype=float).reshape(-1, 2)
    n = len(t)
    c = _cost_matrix(robot_xy, t, costs)
    if n == 0:
        return []
    if n == 1:
        return [0]
    if time_limit <= 0:
        raise ValueError(f"time_limit must be > 0 s, got {time_limit}")

    return _solve_open_tour(c, n, time_limit)


def _depot_arcs(c: NDArray[np.float64]) -> NDArray[np.int64]:
    """Integer arc costs over [dummy depot, robot, targets...]: the closed tour from the depot
    is then an open path that starts at the robot (module docstring)."""
    m = len(c) + 1
    arc = np.zeros((m, m), dtype=np.int64)
    arc[1:, 1:] = np.rint(c * COST_SCALE).astype(np.int64)
    big = int(arc.max()) * m + 1
    arc[0, 2:] = big  # the tour must leave the depot for the robot ...
    arc[2:, 1] = big  # ... and never come back to the robot
    arc[1, 0] = big   # the robot is not the last node (unless n == 0)
    return arc


def _solve_open_tour(c: NDArray[np.float64], n: int, time_limit: float) -> list[int]:
    """OR-Tools routing over :func:`_depot_arcs`; the visit order of the n targets."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    table = _depot_arcs(c).tolist()
    manager = pywrapcp.RoutingIndexManager(n + 2, 1, 0)
    routing = pywrapcp.RoutingModel(manager)

    def cost(i: int, j: int) -> int:
        return int(table[manager.IndexToNode(i)][manager.IndexToNode(j)])

    routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitCallback(cost))
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    if n > 8:
        params.local_search_metaheuristic = (
            routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH)
        params.time_limit.FromMilliseconds(max(1, int(time_limit * 1000)))
    else:
        # small instances: OR-Tools' depth-first search with propagation explores the whole
        # tree and returns the optimum (checked against brute force in tests/test_tour.py);
        # plain greedy descent misses it on ~10% of random instances
        params.local_search_metaheuristic = routing_enums_pb2.LocalSearchMetaheuristic.AUTOMATIC
        params.use_depth_first_search = True
    solution = routing.SolveWithParameters(params)
    if solution is None:  # cannot happen for a complete graph; fall back to nearest first
        return _nearest_neighbour(c)
    order: list[int] = []
    index = routing.Start(0)
    while not routing.IsEnd(index):
        node = manager.IndexToNode(index)
        if node >= 2:
            order.append(node - 2)
        index = solution.Value(routing.NextVar(index))
    return order


def _nearest_neighbour(c: NDArray[np.float64]) -> list[int]:
    n = len(c) - 1
    left, at, order = set(range(n)), 0, []
    while left:
        nxt = min(left, key=lambda j: c[at, j + 1])
        order.append(nxt)
        left.remove(nxt)
        at = nxt + 1
    return order
