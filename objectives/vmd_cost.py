"""The VMD cost's numerics (paper eqs 20-24), with no OMPL: the field's cost grid and the
edge sums that :class:`~ompl_social.objectives.vmd.VMDObjective` (the OMPL objective),
:class:`~ompl_social.planning.cost.VMDCostModel` and the native core share.

The model and the deviations from the printed equations are in
:mod:`ompl_social.objectives.vmd`'s docstring. The field is sampled once per scene on a grid
(:class:`CostGrid`: unit direction and ``ln(1 + |V_gC| / V0)``); an edge's integrals are
composite midpoint sums over pieces no longer than ``spacing`` with nearest-cell lookups in
plain Python lists (:func:`edge_terms`, and :func:`edge_pair` for an edge and its reverse
in one pass over the same samples).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ompl_social.arrays import FloatArray
from ompl_social.model.params import SocialParams
from ompl_social.model.proxemics import ProxemicsField

__all__ = ["CostGrid", "grid_shape", "edge_terms", "edge_pair", "path_cost_terms", "kappa"]


def grid_shape(bounds: tuple[float, float, float, float], resolution: float,
               coarse: float) -> tuple[tuple[float, float, float, float], int, int]:
    """Bounds as floats and the cells (nx, ny) of a cost grid of cell size ``resolution``
    (checked, with the node spacing ``coarse``, to be positive)."""
    xmin, ymin, xmax, ymax = (float(b) for b in bounds)
    if not (resolution > 0 and coarse > 0):
        raise ValueError("CostGrid resolutions must be > 0")
    nx = max(1, int(math.ceil((xmax - xmin) / resolution)))
    ny = max(1, int(math.ceil((ymax - ymin) / resolution)))
    return (xmin, ymin, xmax, ymax), nx, ny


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
        box, nx, ny = grid_shape(bounds, resolution, coarse)
        xmin, ymin, xmax, ymax = box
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
        return cls(box, float(resolution), nx, ny,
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


def _padded_tables(grid: CostGrid, a: list[float], bx: list[float],
                   by: list[float]) -> tuple[int, list[float], list[complex]]:
    """See :meth:`CostGrid.padded_tables`."""
    nx, ny = grid.nx, grid.ny
    aa = np.asarray(a).reshape(ny, nx)
    zz = (np.asarray(bx) + 1j * np.asarray(by)).reshape(ny, nx)
    aa = np.pad(aa, ((0, 1), (0, 1)), mode="edge")
    zz = np.pad(zz, ((0, 1), (0, 1)), mode="edge")
    return nx + 1, aa.ravel().tolist(), zz.ravel().tolist()


def edge_pair(grid: CostGrid, a_: list[float], bx_: list[float], by_: list[float],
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
