"""A baseline: RRT* with an individual asymmetric-Gaussian proxemics cost (no groups).

References
----------
R. Kirby, R. Simmons, J. Forlizzi, "COMPANION: a constraint-optimizing method for
person-acceptable navigation", RO-MAN 2009: each person's personal space is an asymmetric
Gaussian, wider in front than behind; D. V. Lu, D. Hershberger, W. D. Smart, "Layered
costmaps for context-sensitive navigation", IROS 2014: the same Gaussian as the proxemic
layer of ROS's ``social_navigation_layers``, the model Nav2's social costmap plugins keep.

The cost of a person at offset (a, b) in their own frame (a along the heading) is

    c(a, b) = exp(-(a^2 / (2 s_a^2) + b^2 / (2 s_side^2))),  s_a = s_front if a >= 0 else s_rear

and the scene's cost at a point is the largest over the people (a costmap layer keeps the
maximum). An edge of length L costs ``L (1 + weight * mean c)`` along its midpoint samples:
path length plus the integral of the proxemics cost, symmetric and >= L, so RRT* means what
it says and ``L`` is an admissible heuristic. Groups, o-spaces and gaze spaces play no part.

Defaults: ``s_front`` = 1.2 m (Hall's personal distance), ``s_side`` = 2/3 and ``s_rear`` =
1/2 of it (Kirby's ratios), ``weight`` = 10 (a metre through a person's centre costs 11 m).

Examples
--------
>>> import numpy as np
>>> c = gauss_cost(np.array([[1.2, 0.0], [-1.2, 0.0], [0.0, 0.0]]), np.array([[0.0, 0.0, 0.0]]))
>>> c.round(3).tolist()   # one sigma ahead; two rear sigmas behind; at the person
[0.607, 0.135, 1.0]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from ompl import base as ob
from ompl import geometric as og

from ompl_social.arrays import FloatArray
from ompl_social.objectives.inner import InnerObjectivePlanner

__all__ = ["GaussProxemics", "GaussGrid", "gauss_cost", "ProxemicsGaussObjective",
           "ProxemicsGaussRRTstar"]


@dataclass(frozen=True)
class GaussProxemics:
    """Shape and weight of the individual Gaussian (module docstring)."""

    s_front: float = 1.2
    s_side: float = 0.8
    s_rear: float = 0.6
    weight: float = 10.0
    cutoff: float = 0.01

    def __post_init__(self) -> None:
        for name in ("s_front", "s_side", "s_rear", "weight", "cutoff"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"GaussProxemics.{name} must be a positive number, got {v!r}")


def gauss_cost(points: ArrayLike, poses: ArrayLike,
               shape: GaussProxemics | None = None) -> FloatArray:
    """Proxemics cost (the largest person's Gaussian) at ``points`` (m, 2); 0 below cutoff."""
    g = shape or GaussProxemics()
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    q = np.asarray(poses, dtype=float).reshape(-1, 3)
    out = np.zeros(len(p))
    for x, y, th in q:
        dx, dy = p[:, 0] - x, p[:, 1] - y
        a = math.cos(th) * dx + math.sin(th) * dy
        b = -math.sin(th) * dx + math.cos(th) * dy
        sa = np.where(a >= 0, g.s_front, g.s_rear)
        out = np.maximum(out, np.exp(-(a * a / (2 * sa * sa) + b * b / (2 * g.s_side ** 2))))
    res: FloatArray = np.where(out >= g.cutoff, out, 0.0)
    return res


@dataclass(frozen=True, eq=False)
class GaussGrid:
    """:func:`gauss_cost` sampled at cell centres (row-major list, one padded row/column)."""

    bounds: tuple[float, float, float, float]
    resolution: float
    nx: int
    ny: int
    values: list[float] = field(repr=False)

    @classmethod
    def build(cls, poses: ArrayLike, bounds: tuple[float, float, float, float],
              shape: GaussProxemics | None = None, resolution: float = 0.05) -> GaussGrid:
        xmin, ymin, xmax, ymax = (float(b) for b in bounds)
        nx = max(1, int(math.ceil((xmax - xmin) / resolution)))
        ny = max(1, int(math.ceil((ymax - ymin) / resolution)))
        cx = xmin + resolution * (np.arange(nx + 1) + 0.5)
        cy = ymin + resolution * (np.arange(ny + 1) + 0.5)
        gx, gy = np.meshgrid(cx, cy)
        c = gauss_cost(np.stack([gx.ravel(), gy.ravel()], axis=1), poses, shape)
        return cls((xmin, ymin, xmax, ymax), float(resolution), nx, ny, c.tolist())

    def lookup(self, x: float, y: float) -> float:
        ix = min(max(int((x - self.bounds[0]) / self.resolution), 0), self.nx)
        iy = min(max(int((y - self.bounds[1]) / self.resolution), 0), self.ny)
        return self.values[iy * (self.nx + 1) + ix]


def _motion_cost_fn(grid: GaussGrid, weight: float, spacing: float) -> Any:
    """``motionCost`` as a closure over the grid (no attribute lookups per call)."""
    x0, y0 = grid.bounds[0], grid.bounds[1]
    inv = 1.0 / grid.resolution
    ispc = 1.0 / spacing
    stride = grid.nx + 1
    mx, my = grid.nx, grid.ny
    vals = grid.values
    sqrt, cost = math.sqrt, ob.Cost

    def motion_cost(s1: Any, s2: Any) -> Any:
        x1 = s1[0]
        y1 = s1[1]
        dx = s2[0] - x1
        dy = s2[1] - y1
        length = sqrt(dx * dx + dy * dy)
        if length == 0.0:
            return cost(0.0)
        n = int(length * ispc) + 1
        sx = dx * inv / n
        sy = dy * inv / n
        fx = (x1 - x0) * inv + 0.5 * sx
        fy = (y1 - y0) * inv + 0.5 * sy
        acc = 0.0
        for _ in range(n):
            ix = int(fx)
            iy = int(fy)
            ix = 0 if ix < 0 else (mx if ix > mx else ix)
            iy = 0 if iy < 0 else (my if iy > my else iy)
            acc += vals[iy * stride + ix]
            fx += sx
            fy += sy
        return cost(length * (1.0 + weight * acc / n))

    return motion_cost


class ProxemicsGaussObjective(ob.OptimizationObjective):  # type: ignore[misc]
    """Path length plus the weighted integral of the individual Gaussian cost.

    Parameters
    ----------
    si : ob.SpaceInformation
        2-D real-vector space information.
    grid : GaussGrid
    weight : float
    spacing : float
        Longest piece (m) of an edge's midpoint sum.
    """

    def __init__(self, si: Any, grid: GaussGrid, weight: float = 10.0,
                 spacing: float = 0.1) -> None:
        super().__init__(si)
        self.grid = grid
        self.weight = float(weight)
        self.spacing = float(spacing)
        # OMPL's trampoline finds an instance attribute first: the hot callback is a closure
        self.motionCost = _motion_cost_fn(grid, self.weight,  # type: ignore[method-assign]
                                          self.spacing)

    def stateCost(self, _state: Any) -> Any:
        return ob.Cost(0.0)

    def motionCost(self, s1: Any, s2: Any) -> Any:  # shadowed per instance by the closure
        return _motion_cost_fn(self.grid, self.weight, self.spacing)(s1, s2)

    def motionCostHeuristic(self, s1: Any, s2: Any) -> Any:
        return ob.Cost(math.hypot(s1[0] - s2[0], s1[1] - s2[1]))

    def isSymmetric(self) -> bool:
        return True

    def path_cost(self, path: ArrayLike) -> float:
        """Cost of a polyline (k, 2)."""
        p = np.asarray(path, dtype=float).reshape(-1, 2)
        total = 0.0
        for (x1, y1), (x2, y2) in zip(p[:-1].tolist(), p[1:].tolist(), strict=True):
            total += self.motionCost([x1, y1], [x2, y2]).value()
        return total


class ProxemicsGaussRRTstar(InnerObjectivePlanner):  # type: ignore[misc]
    """RRT* optimising :class:`ProxemicsGaussObjective`, as a drop-in OMPL planner.

    Like VMD-RRT*'s planner it runs an inner ``og.RRTstar`` on a clone of its problem
    definition carrying the objective and hands the solution back
    (:class:`~ompl_social.objectives.inner.InnerObjectivePlanner`).

    Parameters
    ----------
    si : ob.SpaceInformation
    poses : array_like of shape (n, 3)
        The people (x, y, heading).
    bounds : tuple of float
        The map; the cost grid covers it.
    shape : GaussProxemics, optional
    range : float
        RRT* steering range (m); 0 lets OMPL choose.
    spacing : float
        Longest piece (m) of the edge integrals.
    """

    def __init__(self, si: Any, poses: ArrayLike, bounds: tuple[float, float, float, float],
                 shape: GaussProxemics | None = None, *, range: float = 1.5,
                 spacing: float = 0.1, name: str = "ProxemicsGaussRRTstar") -> None:
        super().__init__(si, name)
        self.shape = shape or GaussProxemics()
        self.grid = GaussGrid.build(poses, bounds, self.shape)
        self._range = float(range)
        self._spacing = float(spacing)

    @property
    def objective(self) -> ProxemicsGaussObjective:
        objective: ProxemicsGaussObjective = self._ensure_inner()
        return objective

    def getPlannerData(self, data: Any) -> None:  # the tree, for ompl.tools.Benchmark
        if self._inner is not None:
            self._inner.getPlannerData(data)

    def _build(self) -> tuple[ProxemicsGaussObjective, Any]:
        objective = ProxemicsGaussObjective(self._si, self.grid, self.shape.weight,
                                            self._spacing)
        inner = og.RRTstar(self._si)
        inner.setKNearest(False)  # r-disc capped by the range, as VMD-RRT*
        if self._range > 0:
            inner.setRange(self._range)
        return objective, inner
