"""VMD-RRT* (paper Algorithm 1) as a drop-in OMPL planner.

OMPL glue (measured with the OMPL 2.0.1 nanobind bindings, docs/planning.md): Python
overrides of ``setup`` / ``setProblemDefinition`` / ``solve`` on a subclass of
``og.InformedRRTstar`` never reach C++ (none is called by ``SimpleSetup`` or
``ompl.tools.Benchmark``), but those of an ``ob.Planner`` subclass do. So
:class:`VMDRRTstar` is an ``ob.Planner`` that runs an inner ``og.InformedRRTstar`` (or
``og.RRTstar``) on a clone of its problem definition carrying the
:class:`~ompl_social.objectives.vmd.VMDObjective`, and hands the solution back to the
outer problem definition. It therefore works in any ``SimpleSetup`` and in
``ompl.tools.Benchmark`` next to built-in planners whatever objective they optimise.
"""

from __future__ import annotations

import math
from typing import Any

from ompl import base as ob
from ompl import geometric as og

from ompl_social.model.params import SocialParams
from ompl_social.model.proxemics import ProxemicsField
from ompl_social.objectives.native import resolve_backend
from ompl_social.objectives.vmd import CostGrid, VMDObjective
from ompl_social.objectives.vmd_native import make_objective

__all__ = ["VMDRRTstar", "DEFAULT_RANGE", "DEFAULT_PLAN_SPACING", "PRUNE_THRESHOLD"]

#: VMD-RRT*'s default steering range (m): short edges keep the edge integrals cheap and
#: accurate (measured on ``default``: more iterations/s than OMPL's 0.2 x diagonal).
DEFAULT_RANGE = 1.5

#: Fractional improvement of the best cost at which the informed VMD-RRT* prunes its tree
#: (InformedRRTstar's own default, 0, prunes at every improvement).
PRUNE_THRESHOLD = 0.2

#: Piece length (m) of the edge integrals VMD-RRT* optimises (reported costs,
#: :class:`~ompl_social.planning.query.PlanResult` and the benchmark, use
#: ``plan_path(spacing=)``, 0.1 m).
DEFAULT_PLAN_SPACING = 0.1


class VMDRRTstar(ob.Planner):  # type: ignore[misc]
    """VMD-RRT* (Algorithm 1) as an OMPL planner: (Informed)RRT* with the VMD objective.

    Drop-in: use it in ``SimpleSetup.setPlanner`` or ``ompl.tools.Benchmark.addPlanner``
    like a built-in planner. Whatever objective the problem definition carries, this
    planner optimises :class:`~ompl_social.objectives.vmd.VMDObjective` (eqs 20-24, on a
    clone of the problem definition) and hands its solution back.

    Parameters
    ----------
    si : ob.SpaceInformation
        2-D real-vector space information.
    field : ProxemicsField
        The scene field V_gC.
    params : SocialParams, optional
        Cost weights (defaults to ``field.params``).
    informed : bool
        InformedRRTstar (informed sampling, pruning) when True, plain RRTstar else.
    grid : CostGrid, optional
        Precomputed field grid (see :class:`~ompl_social.objectives.vmd.CostGrid`).
    range : float
        RRT* steering range (m); 0 lets OMPL choose (0.2 x the map's diagonal).
    spacing : float
        Longest piece (m) of the edge integrals it optimises (:data:`DEFAULT_PLAN_SPACING`).
    knearest : bool
        k-nearest rewiring (OMPL's default) instead of the r-disc whose radius is capped
        by ``range``; the r-disc keeps edges short, so each ``motionCost`` is cheap.
    name : str, optional
        Defaults to "VMDRRTstar" / "VMDRRTstar-uninformed".
    backend : str, optional
        ``"native"`` (the objective's callbacks in C++; the default when the native core
        loads) or ``"python"`` (:mod:`ompl_social.objectives.native`). Same costs, same
        plans for a seed and an iteration budget.

    Notes
    -----
    ``getPlannerData`` is not overridden (docs/planning.md): call :meth:`tree` for the
    inner planner's tree.
    """

    def __init__(self, si: Any, field: ProxemicsField, params: SocialParams | None = None, *,
                 informed: bool = True, grid: CostGrid | None = None,
                 range: float = DEFAULT_RANGE, spacing: float = DEFAULT_PLAN_SPACING,
                 knearest: bool = False, name: str | None = None,
                 backend: str | None = None) -> None:
        super().__init__(si, name or ("VMDRRTstar" if informed else "VMDRRTstar-uninformed"))
        self._si = si
        self.field = field
        self.params = params or field.params
        self.informed = informed
        self._grid = grid
        self._range = float(range)
        self._spacing = float(spacing)
        self._knearest = bool(knearest)
        self.backend = resolve_backend(backend)
        self._objective: VMDObjective | None = None
        self._inner: Any = None
        self._inner_pdef: Any = None

    # --- OMPL planner interface (Python overrides reach C++ for ob.Planner) ----------
    def setup(self) -> None:
        super().setup()
        self._ensure_inner()

    def clear(self) -> None:
        super().clear()
        if self._inner is not None:
            self._inner.clear()
        self._inner_pdef = None

    def solve(self, ptc: Any) -> Any:
        objective = self._ensure_inner()
        pdef = self.getProblemDefinition()
        if self._inner_pdef is None:
            goal = pdef.getGoal()
            try:
                gs = goal.getState()
                objective.goal = (gs[0], gs[1], goal.getThreshold())
            except AttributeError:  # not a GoalState: no solution heuristic
                objective.goal = None
            self._inner_pdef = pdef.clone()
            self._inner_pdef.clearSolutionPaths()
            self._inner_pdef.setOptimizationObjective(objective)
            self._inner.setProblemDefinition(self._inner_pdef)
            self._inner.setup()
        status = self._inner.solve(ptc)
        ipd = self._inner_pdef
        if ipd.hasSolution():
            pdef.addSolutionPath(ipd.getSolutionPath(), ipd.hasApproximateSolution(),
                                 ipd.getSolutionDifference(), self.getName())
        return status

    # --- extras ----------------------------------------------------------------------
    @property
    def objective(self) -> VMDObjective:
        """The VMD objective the inner planner optimises."""
        return self._ensure_inner()

    @property
    def inner(self) -> Any:
        """The inner ``og.InformedRRTstar`` / ``og.RRTstar``."""
        self._ensure_inner()
        return self._inner

    def numIterations(self) -> int:
        return int(self._inner.numIterations()) if self._inner is not None else 0

    def bestCost(self) -> Any:
        """Best VMD cost so far (OMPL's view of it); infinite before a solution."""
        if self._inner is None:
            return ob.Cost(math.inf)
        return self._inner.bestCost()

    def tree(self, data: Any) -> None:
        """Fill ``data`` (an ``ob.PlannerData``) with the inner planner's tree."""
        if self._inner is not None:
            self._inner.getPlannerData(data)

    def release(self) -> None:
        """Drop the inner planner, its problem definition and the objective."""
        if self._inner is not None:
            self._inner.clear()
        self._inner_pdef = None
        self._inner = None
        self._objective = None

    def _ensure_inner(self) -> VMDObjective:
        if self._inner is not None and self._objective is not None:
            return self._objective
        si = self._si
        objective: VMDObjective = make_objective(si, self.field, self.params, grid=self._grid,
                                                 spacing=self._spacing, backend=self.backend)
        inner = og.InformedRRTstar(si) if self.informed else og.RRTstar(si)
        if self._range > 0:
            inner.setRange(self._range)
        inner.setKNearest(self._knearest)
        if self.informed:
            # InformedRRTstar prunes its tree at every improvement (threshold 0); with the
            # VMD bound (2.25 per m against ~12 paid) that rarely removes anything but
            # cost a third of the iterations (docs/planning.md): prune at 20 % gains
            inner.setPruneThreshold(PRUNE_THRESHOLD)
        self._objective = objective
        self._inner = inner
        return objective
