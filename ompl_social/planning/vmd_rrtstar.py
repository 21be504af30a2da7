"""VMD-RRT* (paper Algorithm 1) as a drop-in OMPL planner.

:class:`VMDRRTstar` is an :class:`~ompl_social.objectives.inner.InnerObjectivePlanner`: an
``ob.Planner`` that runs an inner ``og.InformedRRTstar`` (or ``og.RRTstar``) on a clone of
its problem definition carrying the :class:`~ompl_social.objectives.vmd.VMDObjective`, and
hands the solution back (why, in that module). It therefore works in any ``SimpleSetup``
and in ``ompl.tools.Benchmark`` next to built-in planners whatever objective they optimise.
"""

from __future__ import annotations

from typing import Any

from ompl import geometric as og

from ompl_social.model.params import SocialParams
from ompl_social.model.proxemics import ProxemicsField
from ompl_social.objectives.backend import resolve_backend
from ompl_social.objectives.inner import InnerObjectivePlanner
from ompl_social.objectives.vmd import VMDObjective
from ompl_social.objectives.vmd_cost import CostGrid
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


class VMDRRTstar(InnerObjectivePlanner):  # type: ignore[misc]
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
        Precomputed field grid (see :class:`~ompl_social.objectives.vmd_cost.CostGrid`).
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
        loads) or ``"python"`` (:mod:`ompl_social.objectives.backend`). Same costs, same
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
        self.field = field
        self.params = params or field.params
        self.informed = informed
        self._grid = grid
        self._range = float(range)
        self._spacing = float(spacing)
        self._knearest = bool(knearest)
        self.backend = resolve_backend(backend)

    def _prepare(self, objective: Any, pdef: Any) -> None:
        goal = pdef.getGoal()
        try:
            gs = goal.getState()
            objective.goal = (gs[0], gs[1], goal.getThreshold())
        except AttributeError:  # not a GoalState: no solution heuristic
            objective.goal = None

    @property
    def objective(self) -> VMDObjective:
        """The VMD objective the inner planner optimises."""
        objective: VMDObjective = self._ensure_inner()
        return objective

    def _build(self) -> tuple[VMDObjective, Any]:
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
        return objective, inner
