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
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from ompl import base as ob

from ompl_social.arrays import FloatArray
from ompl_social.model.params import SocialParams
from ompl_social.model.proxemics import ProxemicsField

__all__ = ["CostGrid", "VMDObjective", "edge_terms", "path_cost_terms", "kappa"]


def kappa(params: SocialParams) -> float:
    """Admissible cost per metre, ``delta_dis + delta_dir (w - l)``: cost >= kappa * length.

    Examples
    --------
    >>> kappa(SocialParams())  # Table I: delta_dis = 1, delta_dir = 5, w = 1.25, l = 1
    2.25
    """
    return params.delta_dis + params.delta_dir * (params.w - params.l)


@dataclass(frozen=True, eq=False)
class CostGrid:
    """The scene field's unit direction and ``ln(1 + |V_gC| / V0)`` sampled on a grid.

    The field is evaluated at nodes ``coarse`` metres apart and bilinearly refined to cells
    of size ``resolution`` (cell-centred), so building it is cheap (tens of ms for a
    14 m x 14 m map) while lookups are one list index.

    Attributes
    ----------
    bounds : tuple of float
        (xmin, ymin, xmax, ymax) covered by the grid.
    resolution : float
        Cell size in metres.
    nx, ny : int
        Cells along x and y.
    ux, uy, g : list of float
        Row-major (index ``iy * nx + ix``) unit field direction and ``ln(1 + |V|/V0)``.
    """

    bounds: tuple[float, float, float, float]
    resolution: float
    nx: int
    ny: int
    ux: list[float] = field(repr=False)
    uy: list[float] = field(repr=False)
    g: list[float] = field(repr=False)
    _tables: dict[tuple[Any, ...], Any] = field(default_factory=dict, repr=False)
    _todo: set[Any] = field(default_factory=set, repr=False)

    @classmethod
    def build(cls, vfield: ProxemicsField, bounds: tuple[float, float, float, float],
              resolution: float = 0.05, coarse: float = 0.1) -> CostGrid:
        """Sample ``vfield`` over ``bounds`` (uses ``vfield.params.field_ref`` as V0)."""
        xmin, ymin, xmax, ymax = (float(b) for b in bounds)
        if resolution <= 0 or coarse <= 0:
            raise ValueError("CostGrid resolutions must be > 0")
        nx = max(1, int(math.ceil((xmax - xmin) / resolution)))
        ny = max(1, int(math.ceil((ymax - ymin) / resolution)))
        kx = int(math.ceil((xmax - xmin) / coarse)) + 1
        ky = int(math.ceil((ymax - ymin) / coarse)) + 1
        xs = xmin + coarse * np.arange(kx)
        ys = ymin + coarse * np.arange(ky)
        gx, gy = np.meshgrid(xs, ys)
        v = vfield.at(np.stack([gx.ravel(), gy.ravel()], axis=1)).reshape(ky, kx, 2)
        mag = np.hypot(v[..., 0], v[..., 1])
        with np.errstate(invalid="ignore", divide="ignore"):
            u = np.where(mag[..., None] > 0, v / mag[..., None], 0.0)
        g = np.log1p(mag / vfield.params.field_ref)
        cx = xmin + resolution * (np.arange(nx) + 0.5)
        cy = ymin + resolution * (np.arange(ny) + 0.5)
        fux = _bilinear(u[..., 0], xmin, ymin, coarse, cx, cy)
        fuy = _bilinear(u[..., 1], xmin, ymin, coarse, cx, cy)
        fg = _bilinear(g, xmin, ymin, coarse, cx, cy)
        return cls((xmin, ymin, xmax, ymax), float(resolution), nx, ny,
                   fux.ravel().tolist(), fuy.ravel().tolist(), fg.ravel().tolist())

    def ensure(self, x1: float, y1: float, x2: float, y2: float) -> None:
        """Make the cells of the box spanned by (x1, y1) and (x2, y2) known (all are)."""

    def ensure_segment(self, x1: float, y1: float, x2: float, y2: float) -> None:
        """Make every cell an edge's sums can read known (all are)."""

    def scaled_tables(self, params: SocialParams) -> tuple[list[float], list[float], list[float]]:
        """Per-cell tables of :meth:`VMDObjective.edge_cost`, cached per weights.

        ``A = delta_dis + delta_dir w + delta_mag g`` and ``(Bx, By) = delta_dir l u``, so
        an edge's cost is ``(L sum A - dx sum Bx - dy sum By) / n``.
        """
        key = (params.delta_dis, params.delta_dir, params.delta_mag, params.w, params.l)
        cached = self._tables.get(key)
        if cached is None:
            s = 1.0
            g = np.asarray(self.g)
            a = s * (params.delta_dis + params.delta_dir * params.w + params.delta_mag * g)
            k = s * params.delta_dir * params.l
            cached = (a.tolist(), (k * np.asarray(self.ux)).tolist(),
                      (k * np.asarray(self.uy)).tolist())
            self._tables[key] = cached
        return cached

    def padded_tables(self, params: SocialParams) -> tuple[int, list[float], list[complex]]:
        """(row stride, ``A``, ``Bx + i By``) with one extra (repeated) column and row.

        Any point of the grid's closed bounds then maps to a valid cell by plain truncation,
        and one complex addition sums both direction components. Cached per weights.
        """
        key = ("padded", params.delta_dis, params.delta_dir, params.delta_mag, params.w,
               params.l)
        cached = self._tables.get(key)
        if cached is None:
            a, bx, by = self.scaled_tables(params)
            cached = _padded_tables(self, a, bx, by)
            self._tables[key] = cached
        return cached

    def native_tables(self, params: SocialParams) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``A``, ``Bx``, ``By`` padded as in :meth:`padded_tables`, as flat float64 arrays of
        (ny + 1) x (nx + 1) cells that the native objective reads in place. Cached per weights.
        """
        key = ("native", params.delta_dis, params.delta_dir, params.delta_mag, params.w,
               params.l)
        cached = self._tables.get(key)
        if cached is None:
            cached = tuple(np.pad(np.asarray(t, dtype=float).reshape(self.ny, self.nx),
                                  ((0, 1), (0, 1)), mode="edge").ravel()
                           for t in self.scaled_tables(params))
            self._tables[key] = cached
        return cached

    def lookup(self, points: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(ux, uy, g) at ``points`` (m, 2), nearest cell (vectorised, for tests/reports)."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        if self._todo and len(p):
            self.ensure(float(p[:, 0].min()), float(p[:, 1].min()), float(p[:, 0].max()),
                        float(p[:, 1].max()))
        ix = np.clip(((p[:, 0] - self.bounds[0]) / self.resolution).astype(int), 0, self.nx - 1)
        iy = np.clip(((p[:, 1] - self.bounds[1]) / self.resolution).astype(int), 0, self.ny - 1)
        k = iy * self.nx + ix
        return (np.asarray(self.ux)[k], np.asarray(self.uy)[k], np.asarray(self.g)[k])


def _bilinear(values: NDArray[Any], x0: float, y0: float, h: float, cx: NDArray[Any],
              cy: NDArray[Any]) -> FloatArray:
    """Bilinear interpolation of node ``values`` (ky, kx) at the grid ``cy`` x ``cx``."""
    ky, kx = values.shape
    fx = np.clip((cx - x0) / h, 0.0, kx - 1.000001)
    fy = np.clip((cy - y0) / h, 0.0, ky - 1.000001)
    ix = fx.astype(int)
    iy = fy.astype(int)
    tx = (fx - ix)[None, :]
    ty = (fy - iy)[:, None]
    v00 = values[np.ix_(iy, ix)]
    v01 = values[np.ix_(iy, ix + 1)]
    v10 = values[np.ix_(iy + 1, ix)]
    v11 = values[np.ix_(iy + 1, ix + 1)]
    out: FloatArray = (1 - ty) * ((1 - tx) * v00 + tx * v01) + ty * ((1 - tx) * v10 + tx * v11)
    return out


def edge_terms(grid: CostGrid, params: SocialParams, x1: float, y1: float, x2: float,
               y2: float, spacing: float = 0.1) -> tuple[float, float, float]:
    """The three weighted terms (dis, dir, mag) of one edge's VMD cost (eqs 22-24).

    ``dis = delta_dis L``, ``dir = delta_dir (w L - l * sum_k (d . u_k) L / n)``,
    ``mag = delta_mag * sum_k g_k L / n`` with n = 1 + floor(L / spacing) midpoint samples.
    Their sum is :meth:`VMDObjective.motionCost` (same samples), up to rounding.
    """
    dx = x2 - x1
    dy = y2 - y1
    length = math.sqrt(dx * dx + dy * dy)
    if length == 0.0:
        return (0.0, 0.0, 0.0)
    n = 1 + int(length / spacing)
    if grid._todo:
        grid.ensure_segment(x1, y1, x2, y2)
    sux, suy, sg = _sums(grid, x1, y1, dx, dy, n)
    dis = params.delta_dis * length
    dirr = params.delta_dir * (params.w * length - params.l * (dx * sux + dy * suy) / n)
    mag = params.delta_mag * length * sg / n
    return (dis, dirr, mag)


def _sums(grid: CostGrid, x1: float, y1: float, dx: float, dy: float,
          n: int) -> tuple[float, float, float]:
    inv = 1.0 / grid.resolution
    fx = (x1 - grid.bounds[0]) * inv + 0.5 * dx * inv / n
    fy = (y1 - grid.bounds[1]) * inv + 0.5 * dy * inv / n
    sx = dx * inv / n
    sy = dy * inv / n
    nx = grid.nx
    mx = nx - 1
    my = grid.ny - 1
    ux, uy, g = grid.ux, grid.uy, grid.g
    a = b = c = 0.0
    for _ in range(n):
        ix = int(fx)
        iy = int(fy)
        if ix > mx:
            ix = mx
        elif ix < 0:
            ix = 0
        if iy > my:
            iy = my
        elif iy < 0:
            iy = 0
        k = iy * nx + ix
        a += ux[k]
        b += uy[k]
        c += g[k]
        fx += sx
        fy += sy
    return a, b, c


def path_cost_terms(grid: CostGrid, params: SocialParams, path: ArrayLike,
                    spacing: float = 0.1) -> tuple[float, float, float]:
    """(dis, dir, mag) of a polyline ``path`` (k, 2): the sums of :func:`edge_terms`."""
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    tot = [0.0, 0.0, 0.0]
    for (x1, y1), (x2, y2) in zip(p[:-1].tolist(), p[1:].tolist(), strict=True):
        t = edge_terms(grid, params, x1, y1, x2, y2, spacing)
        tot[0] += t[0]
        tot[1] += t[1]
        tot[2] += t[2]
    return (tot[0], tot[1], tot[2])


_Cost = ob.Cost


def _padded_tables(grid: CostGrid, a: list[float], bx: list[float],
                   by: list[float]) -> tuple[int, list[float], list[complex]]:
    """See :meth:`CostGrid.padded_tables`."""
    nx, ny = grid.nx, grid.ny
    aa = np.asarray(a).reshape(ny, nx)
    zz = (np.asarray(bx) + 1j * np.asarray(by)).reshape(ny, nx)
    aa = np.pad(aa, ((0, 1), (0, 1)), mode="edge")
    zz = np.pad(zz, ((0, 1), (0, 1)), mode="edge")
    return nx + 1, aa.ravel().tolist(), zz.ravel().tolist()


def _edge_pair(grid: CostGrid, a_: list[float], bx_: list[float], by_: list[float],
               stride: int, pa: list[float], pz: list[complex], inv_spacing: float,
               x1: float, y1: float, x2: float, y2: float) -> tuple[float, float]:
    """Forward and reverse cost of one edge (see :meth:`VMDObjective._pair`)."""
    dx = x2 - x1
    dy = y2 - y1
    length = math.sqrt(dx * dx + dy * dy)
    if length == 0.0:
        return (0.0, 0.0)
    if grid._todo:
        grid.ensure_segment(x1, y1, x2, y2)
    x0, y0, xm, ym = grid.bounds
    n = int(length * inv_spacing) + 1
    inv = 1.0 / grid.resolution
    sx = dx * inv / n
    sy = dy * inv / n
    fx = (x1 - x0) * inv + 0.5 * sx
    fy = (y1 - y0) * inv + 0.5 * sy
    b: complex
    a = b = 0.0
    if x0 <= x1 <= xm and x0 <= x2 <= xm and y0 <= y1 <= ym and y0 <= y2 <= ym:
        # inside the grid (every state of the space): the padded tables carry one extra
        # column and row, so no cell index needs clamping
        for _ in range(n):
            k = int(fy) * stride + int(fx)
            a += pa[k]
            b += pz[k]
            fx += sx
            fy += sy
    else:
        nx = grid.nx
        mx = nx - 1
        my = grid.ny - 1
        for _ in range(n):
            k = min(max(int(fy), 0), my) * nx + min(max(int(fx), 0), mx)
            a += a_[k]
            b += complex(bx_[k], by_[k])
            fx += sx
            fy += sy
    la = length * a
    d = dx * b.real + dy * b.imag
    return ((la - d) / n, (la + d) / n)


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
                    fwd, bwd = _edge_pair(*slow, x1, y1, x2, y2)
                else:
                    la = length * a
                    d = dx * b.real + dy * b.imag
                    fwd = (la - d) / n
                    bwd = (la + d) / n
        else:
            fwd, bwd = _edge_pair(*slow, x1, y1, x2, y2)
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
        return self.kappa * math.hypot(x2 - x1, y2 - y1)

    def edge_cost(self, x1: float, y1: float, x2: float, y2: float) -> float:
        """VMD cost of the straight motion (x1, y1) -> (x2, y2)."""
        return self._pair(x1, y1, x2, y2)[0]

    def _pair(self, x1: float, y1: float, x2: float, y2: float) -> tuple[float, float]:
        """(cost of (x1, y1) -> (x2, y2), cost of the reverse edge), from one midpoint sum.

        The reverse edge has the same midpoints and the opposite tangent: only the sign of
        the direction sum changes.
        """
        return _edge_pair(self.grid, self._a, self._bx, self._by, self._stride, self._pa,
                          self._pz, self._inv_spacing, x1, y1, x2, y2)

    def terms(self, x1: float, y1: float, x2: float, y2: float) -> tuple[float, float, float]:
        """(dis, dir, mag) VMD terms of one edge; their sum is :meth:`edge_cost`."""
        return edge_terms(self.grid, self.params, x1, y1, x2, y2, self.spacing)

    def path_terms(self, path: ArrayLike) -> tuple[float, float, float]:
        """(dis, dir, mag) VMD terms of a polyline (k, 2)."""
        return path_cost_terms(self.grid, self.params, path, self.spacing)

    def path_cost(self, path: ArrayLike) -> float:
        """VMD cost of a polyline (k, 2)."""
        return float(sum(self.path_terms(path)))
