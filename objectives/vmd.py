"""The VMD-RRT* edge cost (paper eqs 20-24) as an OMPL optimisation objective.

References
----------
Mu et al., Section II.C.2, eqs 20-24 and Algorithm 1. The cost of an edge (a straight
segment ``s(t)``, ``t`` in [0, L]) is

    C = delta_dis * L
      + delta_dir * integral_0^L (w - l cos(angle(s', V_gC(s)))) ds
      + delta_mag * integral_0^L ln(1 + |V_gC(s)| / V0) ds

which deviates from the printed equations (docs/design.md, "VMD cost"): eq 23 is taken
with the edge's tangent (the paper writes the path point where the tangent is meant);
eq 24's ``ln |V_gC|`` at one end can be negative and is not a path integral, so the
integrand is ``ln(1 + |V_gC| / V0)``; the paper's ``Dis`` (distance of the new state to the
goal, added to every edge) would make a path's cost depend on its number of vertices, so
the edge's length is the cost term and the distance to the goal is the cost-to-go.

The cost is additive and non-negative, and because ``cos <= 1`` and ``ln(1 + .) >= 0``,

    C >= kappa * L,    kappa = delta_dis + delta_dir * (w - l),

an admissible heuristic (kappa times the distance to the goal is the cost-to-go).

OMPL glue (measured with the 2.0.1 nanobind bindings, docs/design.md): the
direction term makes ``C(a -> b) != C(b -> a)``. A subclass of
``ob.PathLengthOptimizationObjective`` cannot say so (its Python ``isSymmetric`` never
reaches C++), and RRT* then reuses the cost of ``nbr -> new`` for the rewiring edge
``new -> nbr``: measured on ``default`` it returned paths with a *higher* VMD cost than
path-length RRT*'s. :class:`VMDObjective` therefore subclasses ``ob.OptimizationObjective``
(whose ``isSymmetric`` override does reach C++). Its informed sampler is then OMPL's
rejection sampler, which accepts x when ``motionCostHeuristic(start, x) + costToGo(x)`` is
below the best cost; ``costToGo`` overrides do not reach C++, so when a goal is given
``motionCostHeuristic(s1, s2)`` returns ``kappa (|s1 s2| + max(0, |s2 g| - r_goal))``, the
admissible cost of any solution through s1 and s2 (for s1 = start: the informed ellipse).
RRT* and InformedRRT* call it only with the start as ``s1`` (sampling, pruning and
new-state rejection). :meth:`VMDObjective.lower_bound` is the plain per-edge bound.

Numerics: the field is sampled once per scene on a grid (:class:`CostGrid`); an edge's
integrals are composite midpoint sums over pieces no longer than ``spacing`` with
nearest-cell lookups in plain Python lists, so a ``motionCost`` call never evaluates the
raw field of any person.

Speed (``motionCost`` is called ~40 times per RRT* iteration; each C++ -> Python call costs
~0.4 us before any work, measured): ``motionCost`` is a per-instance closure (OMPL's
trampoline finds instance attributes first) over tables padded by one cell (no clamping)
holding ``A`` and ``Bx + i By`` (one float and one complex addition per sample); the
reverse edge's cost comes from the same samples and answers RRT*'s rewiring query
(:func:`_batch_motion_cost_fn`).

RRT*'s call order: one iteration asks, for the new state ``x``, ``C(p -> x)`` for its
nearest state ``p`` (steering), then ``C(n_i -> x)`` for every neighbour ``n_i`` (``p``
again among them), then, the cost being asymmetric, ``C(x -> n_i)`` in the same order
(skipping the chosen parent) while rewiring. A reverse edge has the same midpoint samples
as its forward edge and the opposite tangent (only the sign of the direction sum changes).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from numpy.typing import ArrayLike
from ompl import base as ob

from ompl_social.model.params import SocialParams
from ompl_social.model.proxemics import ProxemicsField
from ompl_social.objectives.vmd_cost import (
    CostGrid,
    edge_pair,
    edge_terms,
    kappa,
    path_cost_terms,
)

__all__ = ["VMDObjective"]


_Cost = ob.Cost


def _batch_motion_cost_fn(obj: VMDObjective) -> Callable[[ob.State, ob.State], ob.Cost]:
    """``motionCost`` as a closure that answers RRT*'s rewiring queries from its own sums.

    Given RRT*'s call order (module docstring), each incoming call computes both costs and
    keeps the reverse one, in call order, for the rewiring call that follows; the repeated
    ``C(p -> x)`` is answered from the first. Any other call (or order) is computed
    directly: answers never depend on the order. Same sums as :meth:`VMDObjective._pair`.
    """
    x0, y0, xm, ym = obj.grid.bounds
    inv = 1.0 / obj.grid.resolution
    ispc, stride, a_, z_ = obj._inv_spacing, obj._stride, obj._pa, obj._pz
    slow = (obj.grid, obj._a, obj._bx, obj._by, stride, a_, z_, ispc)  # no ref to obj
    sqrt, cost, nan = math.sqrt, _Cost, math.nan
    # current batch: target state (cx, cy); first incoming edge (hx, hy) with its forward
    # and reverse costs; the other incoming edges' sources and reverse costs, in order
    cx = cy = hx = hy = hf = hb = nan
    bx: list[float] = []
    by: list[float] = []
    bc: list[float] = []
    ptr = 0

    def motion_cost(s1: ob.State, s2: ob.State) -> ob.Cost:
        nonlocal cx, cy, hx, hy, hf, hb, ptr
        x1 = s1[0]
        y1 = s1[1]
        x2 = s2[0]
        y2 = s2[1]
        keep = False
        if x1 == cx and y1 == cy:  # rewiring: x -> n_i
            i = ptr
            n = len(bx)
            while i < n:
                if bx[i] == x2 and by[i] == y2:
                    ptr = i + 1
                    return cost(bc[i])
                i += 1
            if x2 == hx and y2 == hy:
                return cost(hb)
        elif x2 == cx and y2 == cy:  # incoming: n_i -> x
            if x1 == hx and y1 == hy:
                return cost(hf)
            keep = True
        else:  # a new state: a new batch
            cx = x2
            cy = y2
            hx = x1
            hy = y1
            hf = hb = nan
            bx.clear()
            by.clear()
            bc.clear()
            ptr = 0
        if x0 <= x1 <= xm and x0 <= x2 <= xm and y0 <= y1 <= ym and y0 <= y2 <= ym:
            dx = x2 - x1
            dy = y2 - y1
            length = sqrt(dx * dx + dy * dy)
            if length == 0.0:
                fwd = bwd = 0.0
            else:
                n = int(length * ispc) + 1
                r = inv / n
                sx = dx * r
                sy = dy * r
                fx = (x1 - x0) * inv + 0.5 * sx
                fy = (y1 - y0) * inv + 0.5 * sy
                b: complex
                a = b = 0.0
                for _ in range(n):
                    k = int(fy) * stride + int(fx)
                    a += a_[k]
                    b += z_[k]
                    fx += sx
                    fy += sy
                if a != a:  # a cell of a tile not built yet (lazy grid): fill, sum again
                    fwd, bwd = edge_pair(*slow, x1, y1, x2, y2)
                else:
                    la = length * a
                    d = dx * b.real + dy * b.imag
                    fwd = (la - d) / n
                    bwd = (la + d) / n
        else:
            fwd, bwd = edge_pair(*slow, x1, y1, x2, y2)
        if keep:
            bx.append(x1)
            by.append(y1)
            bc.append(bwd)
        elif hf != hf and x1 == hx and y1 == hy and x2 == cx and y2 == cy:
            hf = fwd
            hb = bwd
        return cost(fwd)

    return motion_cost


class VMDObjective(ob.OptimizationObjective):  # type: ignore[misc]
    """VMD-RRT*'s objective (eqs 20-24, docs/design.md) for 2-D real-vector states.

    Parameters
    ----------
    si : ob.SpaceInformation
        A 2-D ``RealVectorStateSpace``'s space information.
    field : ProxemicsField
        The scene field V_gC.
    params : SocialParams
        delta_dis, delta_dir, delta_mag, w, l and field_ref (V0).
    grid : CostGrid, optional
        A precomputed grid (reused across re-plans of one scene); built over the state
        space's bounds otherwise.
    spacing : float
        Longest piece (m) of an edge's midpoint sums.
    goal : tuple of float, optional
        (x, y, radius) of the goal disc: enables the informed solution heuristic in
        ``motionCostHeuristic`` (module docstring).

    Notes
    -----
    Costs are VMD costs (no scaling). ``isSymmetric`` is False (the direction term depends
    on the travel direction). ``motionCostBestEstimate`` is :meth:`lower_bound`.
    """

    def __init__(self, si: ob.SpaceInformation, field: ProxemicsField,
                 params: SocialParams | None = None, *, grid: CostGrid | None = None,
                 spacing: float = 0.1, goal: tuple[float, float, float] | None = None) -> None:
        super().__init__(si)
        self.params = params or field.params
        if grid is None:
            b = si.getStateSpace().getBounds()
            grid = CostGrid.build(field, (b.low[0], b.low[1], b.high[0], b.high[1]))
        if spacing <= 0:
            raise ValueError(f"spacing must be > 0, got {spacing}")
        self.grid = grid
        self.spacing = float(spacing)
        self.kappa = kappa(self.params)
        self._a, self._bx, self._by = grid.scaled_tables(self.params)
        self._inv_spacing = 1.0 / self.spacing
        self._stride, self._pa, self._pz = grid.padded_tables(self.params)
        self.goal = goal
        # OMPL's trampoline finds an instance attribute first: the hot callback is a
        # closure over its tables (no attribute lookups per call).
        self.motionCost = _batch_motion_cost_fn(self)  # type: ignore[method-assign, assignment]

    # --- OMPL overrides --------------------------------------------------------------
    def stateCost(self, _state: ob.State) -> ob.Cost:
        return _Cost(0.0)

    def motionCost(self, s1: ob.State, s2: ob.State) -> ob.Cost:
        # Shadowed per instance by the closure of _batch_motion_cost_fn (same value).
        return _Cost(self.edge_cost(s1[0], s1[1], s2[0], s2[1]))

    def motionCostHeuristic(self, s1: ob.State, s2: ob.State) -> ob.Cost:
        x2 = s2[0]
        y2 = s2[1]
        d = math.hypot(s1[0] - x2, s1[1] - y2)
        g = self.goal
        if g is not None:
            e = math.hypot(x2 - g[0], y2 - g[1]) - g[2]
            if e > 0.0:
                d += e
        return _Cost(self.kappa * d)

    def motionCostBestEstimate(self, s1: ob.State, s2: ob.State) -> ob.Cost:
        return _Cost(self.kappa * math.hypot(s1[0] - s2[0], s1[1] - s2[1]))

    def isSymmetric(self) -> bool:
        return False

    # --- plain Python API ------------------------------------------------------------
    def lower_bound(self, x1: float, y1: float, x2: float, y2: float) -> float:
        """Admissible bound ``kappa * length`` of :meth:`edge_cost`."""
        return float(self.kappa * math.hypot(x2 - x1, y2 - y1))

    def edge_cost(self, x1: float, y1: float, x2: float, y2: float) -> float:
        """VMD cost of the straight motion (x1, y1) -> (x2, y2)."""
        return self._pair(x1, y1, x2, y2)[0]

    def _pair(self, x1: float, y1: float, x2: float, y2: float) -> tuple[float, float]:
        """(cost of (x1, y1) -> (x2, y2), cost of the reverse edge), from one midpoint sum.

        The reverse edge has the same midpoints and the opposite tangent: only the sign of
        the direction sum changes.
        """
        pair: tuple[float, float] = edge_pair(self.grid, self._a, self._bx, self._by,
                                              self._stride, self._pa, self._pz,
                                              self._inv_spacing, x1, y1, x2, y2)
        return pair

    def terms(self, x1: float, y1: float, x2: float, y2: float) -> tuple[float, float, float]:
        """(dis, dir, mag) VMD terms of one edge; their sum is :meth:`edge_cost`."""
        out: tuple[float, float, float] = edge_terms(self.grid, self.params, x1, y1, x2, y2,
                                                     self.spacing)
        return out

    def path_terms(self, path: ArrayLike) -> tuple[float, float, float]:
        """(dis, dir, mag) VMD terms of a polyline (k, 2)."""
        out: tuple[float, float, float] = path_cost_terms(self.grid, self.params, path,
                                                          self.spacing)
        return out

    def path_cost(self, path: ArrayLike) -> float:
        """VMD cost of a polyline (k, 2)."""
        return float(sum(self.path_terms(path)))
