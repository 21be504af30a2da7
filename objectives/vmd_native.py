"""The VMD objective (eqs 20-24) with its OMPL callbacks in C++ (``ompl_social._native``).

:class:`NativeVMDObjective` is the C++ ``osn::VMDObjective`` (native/src/vmd_objective.hpp,
a subclass of OMPL's own ``ompl::base::OptimizationObjective``) with the plain Python API of
:class:`~ompl_social.objectives.vmd.VMDObjective`. Its ``motionCost`` is
:func:`~ompl_social.objectives.vmd._batch_motion_cost_fn` line for line (same midpoint sums
over the same padded tables, the same reverse-edge answers in RRT*'s call order,
:func:`~ompl_social.objectives.vmd.edge_pair`'s arithmetic where the Python uses it), so
both backends return the same costs and, given a seed and an iteration budget, the same
plans (tests/test_native.py). ``isSymmetric`` is false; ``motionCostHeuristic`` is
``kappa (|s1 s2| + max(0, |s2 g| - r_goal))`` with a goal, ``motionCostBestEstimate``
``kappa |s1 s2|``.

No OMPL callback enters Python: the tables are the numpy arrays of
:meth:`~ompl_social.objectives.vmd_cost.CostGrid.native_tables`, handed over once and read in
place. The one Python entry left is a lazy grid's tile fill
(:class:`~ompl_social.planning.tiles.LazyCostGrid`): when a sum meets an unfilled (NaN)
cell, the C++ acquires the GIL, calls ``grid.ensure_segment`` once for the edge (the
tiles along it), and sums again.

Findings (OMPL 2.0.1 wheel): with a C++ objective every virtual of
``OptimizationObjective`` reaches OMPL (``isSymmetric``, ``motionCostHeuristic``,
``allocInformedStateSampler``), and OMPL's cost-to-go (a ``std::function``, not a virtual)
can be set from C++: :meth:`NativeVMDObjective.use_cost_to_go` moves the goal term there.
It is off by default, so that the heuristic, and with it the sampling and pruning, stays
that of the Python objective.
"""

from __future__ import annotations

import math
from typing import Any

from numpy.typing import ArrayLike
from ompl import base as ob

from ompl_social.errors import PlanningError
from ompl_social.model.params import SocialParams
from ompl_social.model.proxemics import ProxemicsField
from ompl_social.objectives.backend import native_module, resolve_backend
from ompl_social.objectives.vmd import VMDObjective
from ompl_social.objectives.vmd_cost import CostGrid, edge_terms, kappa, path_cost_terms

__all__ = ["NativeVMDObjective", "make_objective"]

_nat = native_module()
_Base: Any = _nat.VMDObjective if _nat is not None else object


class NativeVMDObjective(_Base):  # type: ignore[misc]
    """:class:`~ompl_social.objectives.vmd.VMDObjective` with C++ callbacks (module docstring).

    Same parameters and Python API (``edge_cost``, ``terms``, ``path_terms``,
    ``path_cost``, ``lower_bound``, ``goal``, ``grid``, ``params``, ``kappa``).
    """

    def __init__(self, si: ob.SpaceInformation, field: ProxemicsField,
                 params: SocialParams | None = None, *, grid: CostGrid | None = None,
                 spacing: float = 0.1, goal: tuple[float, float, float] | None = None) -> None:
        if _nat is None:
            raise PlanningError("the native core (ompl_social._native) is not available")
        params = params or field.params
        if grid is None:
            b = si.getStateSpace().getBounds()
            grid = CostGrid.build(field, (b.low[0], b.low[1], b.high[0], b.high[1]))
        if spacing <= 0:
            raise ValueError(f"spacing must be > 0, got {spacing}")
        a, bx, by = grid.native_tables(params)
        x0, y0, xm, ym = grid.bounds
        fill = grid.ensure_segment if grid._todo else None
        super().__init__(si, x0, y0, xm, ym, grid.resolution, grid.nx, grid.ny, a, bx, by,
                         float(spacing), kappa(params), fill)
        self.params = params
        self.grid = grid
        self.spacing = float(spacing)
        self.kappa = kappa(params)
        self.goal = goal

    @property
    def goal(self) -> tuple[float, float, float] | None:
        """(x, y, radius) of the goal disc of the informed heuristic, or None."""
        if not self.has_goal:
            return None
        x, y, r = self.native_goal
        return (x, y, r)

    @goal.setter
    def goal(self, g: tuple[float, float, float] | None) -> None:
        if g is None:
            self.clear_goal()
        else:
            self.set_goal(float(g[0]), float(g[1]), float(g[2]))

    def lower_bound(self, x1: float, y1: float, x2: float, y2: float) -> float:
        """Admissible bound ``kappa * length`` of :meth:`edge_cost`."""
        bound: float = self.kappa * math.hypot(x2 - x1, y2 - y1)
        return bound

    def edge_cost(self, x1: float, y1: float, x2: float, y2: float) -> float:
        """VMD cost of the straight motion (x1, y1) -> (x2, y2)."""
        cost: float = self.edge_pair(x1, y1, x2, y2)[0]
        return cost

    def _pair(self, x1: float, y1: float, x2: float, y2: float) -> tuple[float, float]:
        """(cost of the edge, cost of its reverse), as :meth:`VMDObjective._pair`."""
        fwd, bwd = self.edge_pair(x1, y1, x2, y2)
        return (fwd, bwd)

    def terms(self, x1: float, y1: float, x2: float, y2: float) -> tuple[float, float, float]:
        """(dis, dir, mag) VMD terms of one edge; their sum is :meth:`edge_cost`."""
        t: tuple[float, float, float] = edge_terms(self.grid, self.params, x1, y1, x2, y2,
                                                   self.spacing)
        return t

    def path_terms(self, path: ArrayLike) -> tuple[float, float, float]:
        """(dis, dir, mag) VMD terms of a polyline (k, 2)."""
        t: tuple[float, float, float] = path_cost_terms(self.grid, self.params, path,
                                                        self.spacing)
        return t

    def path_cost(self, path: ArrayLike) -> float:
        """VMD cost of a polyline (k, 2)."""
        return float(sum(self.path_terms(path)))


def make_objective(si: ob.SpaceInformation, field: ProxemicsField,
                   params: SocialParams | None = None, *, grid: CostGrid | None = None,
                   spacing: float = 0.1, goal: tuple[float, float, float] | None = None,
                   backend: str | None = None) -> Any:
    """The VMD objective of ``backend`` (:func:`~ompl_social.objectives.backend.resolve_backend`):
    a :class:`NativeVMDObjective` or a Python :class:`~ompl_social.objectives.vmd.VMDObjective`.
    """
    cls = NativeVMDObjective if resolve_backend(backend) == "native" else VMDObjective
    return cls(si, field, params, grid=grid, spacing=spacing, goal=goal)
