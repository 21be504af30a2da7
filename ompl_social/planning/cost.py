"""VMD cost of polylines (eqs 20-24) without OMPL objects: reports and benchmarks."""

from __future__ import annotations

from typing import TYPE_CHECKING

from numpy.typing import ArrayLike

from ompl_social.model.params import SocialParams
from ompl_social.objectives.vmd_cost import CostGrid, kappa, path_cost_terms

if TYPE_CHECKING:
    from ompl_social.planning.planning_scene import PlanningScene

__all__ = ["VMDCostModel"]


class VMDCostModel:
    """VMD cost of polylines: the same sums as :class:`~ompl_social.objectives.vmd.VMDObjective`.

    Parameters
    ----------
    grid : CostGrid
        The scene field sampled on a grid.
    params : SocialParams
        The cost weights.
    spacing : float
        Longest piece (m) of an edge's midpoint sums.
    """

    def __init__(self, grid: CostGrid, params: SocialParams, spacing: float = 0.1) -> None:
        self.grid = grid
        self.params = params
        self.spacing = spacing
        self.kappa = kappa(params)

    @classmethod
    def for_scene(cls, scene: PlanningScene, spacing: float = 0.1) -> VMDCostModel:
        """The model of ``scene`` (its cost grid, built when the scene has none)."""
        grid = scene.cost_grid or CostGrid.build(scene.field, scene.bounds)
        return cls(grid, scene.params, spacing)

    def path_terms(self, path: ArrayLike) -> tuple[float, float, float]:
        """(dis, dir, mag) terms of the polyline ``path`` (k, 2)."""
        terms: tuple[float, float, float] = path_cost_terms(self.grid, self.params, path,
                                                            self.spacing)
        return terms

    def path_cost(self, path: ArrayLike) -> float:
        """VMD cost of the polyline ``path`` (k, 2)."""
        return float(sum(self.path_terms(path)))
