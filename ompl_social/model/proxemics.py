"""The magnetic-dipole proxemics field of people, groups and scenes.

References
----------
Mu et al., Section II.B.1, eqs 7-12. Eq 11 as printed rotates the field vector but not the
point where it is evaluated; we implement the rotated dipole (docs/design.md): the
offset is expressed in the person's frame, eqs 7-8 are evaluated there (at offset / L, the
documented length scale), and the vector is rotated back.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from ompl_social.arrays import FloatArray
from ompl_social.model.params import SocialParams

__all__ = ["ProxemicsField", "dipole", "cutoff_radius", "DEFAULT_TAIL"]

#: Default truncation: a person's field is left out where it is below this fraction of its
#: largest magnitude on the personal circle (cut-off 20.9 m with Table I's constants).
DEFAULT_TAIL = 1e-5
#: Person-point pairs evaluated per vectorised block (bounds the temporaries' memory).
_BLOCK = 1 << 18


def cutoff_radius(params: SocialParams, tail: float) -> float:
    """Distance (m) beyond which one person's field is below ``tail`` of its value at the
    personal radius.

    The dipole of eqs 7-8 has magnitude ``|alpha| sqrt(4x^4 + 5x^2y^2 + y^4) / r^5``, at
    most ``2 |alpha| / r^3`` (on the axis), so at distance rho (m) a person contributes at
    most ``2 |alpha| L^3 / rho^3``. Relative to the largest magnitude on the personal
    circle this is ``(r_p / rho)^3``; it falls below ``tail`` beyond
    ``R = r_p tail^(-1/3)``.

    Examples
    --------
    >>> round(cutoff_radius(SocialParams(), 1e-3), 3)   # r_p = 0.45 m
    4.5
    """
    if not (np.isfinite(tail) and 0.0 < tail < 1.0):
        raise ValueError(f"tail must be in (0, 1), got {tail!r}")
    return float(params.personal_radius * tail ** (-1.0 / 3.0))


def dipole(q: ArrayLike, alpha: float, r_min: float = 0.0) -> FloatArray:
    """Eqs 7-8: the 2-D dipole along +x at the origin, evaluated at offsets ``q`` (..., 2).

    ``M = alpha * (2x^2 - y^2, 3xy) / r^5``, which equals ``-alpha * grad(x / r^3)``.
    Inside ``r_min`` the magnitude is held at its value on the circle ``r = r_min`` (the
    direction is kept), and the field is zero at ``r = 0``.

    Examples
    --------
    On the axis, 2 model units ahead: ``M = (2 alpha / 2^3, 0)``; at (1, 1):
    ``M = alpha (1, 3) / 2^2.5``.

    >>> m = dipole([[2.0, 0.0], [1.0, 1.0]], alpha=-615.0)
    >>> [round(float(v), 4) for v in m[0]] == [-153.75, 0.0]
    True
    >>> [round(float(v), 3) for v in m[1]]
    [-108.718, -326.153]
    """
    q = np.asarray(q, dtype=float)
    x, y = q[..., 0], q[..., 1]
    r2 = x * x + y * y
    r = np.sqrt(r2)
    rc = np.maximum(r, r_min)
    with np.errstate(divide="ignore", invalid="ignore"):
        # alpha / (r^2 rc^3) * (2x^2 - y^2, 3xy): equals eqs 7-8 for r >= r_min
        k = np.where(r > 0, alpha / (r2 * rc**3), 0.0)
    return np.stack([k * (2 * x * x - y * y), k * 3 * x * y], axis=-1)


class ProxemicsField:
    """Superposed dipole proxemics field of a set of people.

    Parameters
    ----------
    poses : array_like of shape (n, 3)
        x, y (m) and heading (rad) of each person.
    params : SocialParams, optional
        Uses ``alpha``, ``length_scale`` (L) and ``personal_radius``.

    Notes
    -----
    The person field is ``S_i(p) = R(th_i) M(R(th_i)^T (p - p_i) / L)`` (eqs 9-11 with the
    rotated evaluation point); a group field is the sum over its members (eq 12) and the
    scene field V_gC the sum over groups, i.e. over everyone.

    With ``tail`` the scene field (``at`` without ``members``) leaves out each person's
    contribution beyond :func:`cutoff_radius` (people found with a k-d tree), so its cost
    grows with the people near each point rather than with everyone. A left-out
    contribution is below ``tail * 2 |alpha| (L / r_p)^3`` (:attr:`tail_bound`), so the
    truncated field differs from the full sum by at most that times the number of people
    farther than the cut-off. Where nobody is that far the sums are the same, bit for bit.

    Examples
    --------
    >>> import numpy as np
    >>> f = ProxemicsField(np.array([[0.0, 0.0, np.pi / 2]]))
    >>> v = f.at(np.array([[0.0, 1.0]]))   # 1 m in front: points back at the person
    >>> bool(v[0, 1] < 0 and abs(v[0, 0]) < 1e-12)
    True
    """

    def __init__(self, poses: ArrayLike, params: SocialParams | None = None, *,
                 tail: float | None = None) -> None:
        p = np.asarray(poses, dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(p)):
            bad = int(np.argwhere(~np.isfinite(p))[0, 0])
            raise ValueError(f"poses must be finite; row {bad} is {p[bad].tolist()}")
        self.poses = p
        self.params = params or SocialParams()
        self._cos = np.cos(p[:, 2])
        self._sin = np.sin(p[:, 2])
        self.tail = tail
        self.cutoff = math.inf if tail is None else cutoff_radius(self.params, tail)
        self._tree: cKDTree | None = None

    def with_tail(self, tail: float | None) -> ProxemicsField:
        """The field of the same people and parameters with another truncation."""
        return ProxemicsField(self.poses, self.params, tail=tail)

    @property
    def tail_bound(self) -> float:
        """Largest magnitude of one person's field beyond the cut-off (0 without one)."""
        if self.tail is None:
            return 0.0
        pr = self.params
        return float(self.tail * 2 * abs(pr.alpha) * (pr.length_scale / pr.personal_radius) ** 3)

    @property
    def n(self) -> int:
        return len(self.poses)

    def per_person(self, points: ArrayLike, members: ArrayLike | None = None) -> FloatArray:
        """Field of each person at each point: ndarray of shape (k, m, 2).

        ``members`` selects people (indices or a boolean mask); all by default.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        idx = np.arange(self.n) if members is None else np.arange(self.n)[np.asarray(members)]
        L = self.params.length_scale
        d = pts[None, :, :] - self.poses[idx, None, :2]  # (k, m, 2)
        c = self._cos[idx, None]
        s = self._sin[idx, None]
        # offset in the person's frame, in model length units
        qx = (c * d[..., 0] + s * d[..., 1]) / L
        qy = (-s * d[..., 0] + c * d[..., 1]) / L
        m = dipole(np.stack([qx, qy], axis=-1), self.params.alpha,
                   self.params.personal_radius / L)
        # rotate back to the world frame
        return np.stack([c * m[..., 0] - s * m[..., 1], s * m[..., 0] + c * m[..., 1]], axis=-1)

    def at(self, points: ArrayLike, members: ArrayLike | None = None) -> FloatArray:
        """Superposed field at ``points`` (m, 2): ndarray of shape (m, 2).

        With ``members`` it is that group's field V_gk (eq 12); without, the scene field
        V_gC.
        """
        pts = np.asarray(points, dtype=float)
        flat = pts.reshape(-1, 2)
        if members is not None:
            idx = np.arange(self.n)[np.asarray(members)]
            out = self._sum(flat, idx)
        elif math.isinf(self.cutoff) or self.n == 0:
            out = self._sum(flat, np.arange(self.n))
        else:
            out = self._truncated(flat)
        return out.reshape(pts.shape[:-1] + (2,)) if pts.ndim > 1 else out.reshape(2)

    def _sum(self, pts: FloatArray, idx: NDArray[np.intp],
             radius: float = math.inf) -> FloatArray:
        """Sum of the fields of people ``idx`` at ``pts`` (m, 2), in blocks of points.

        With a finite ``radius``, a person farther than it from a point adds nothing there.
        People are added in index order, as :meth:`per_person` ``.sum(axis=0)`` does.
        """
        out = np.zeros((len(pts), 2))
        if len(idx) == 0 or len(pts) == 0:
            return out
        step = max(1, _BLOCK // len(idx))
        px = self.poses[idx, 0, None]
        py = self.poses[idx, 1, None]
        c = self._cos[idx, None]
        s = self._sin[idx, None]
        pr = self.params
        inv_l = 1.0 / pr.length_scale
        r_min = pr.personal_radius / pr.length_scale
        for i in range(0, len(pts), step):
            dx = pts[None, i:i + step, 0] - px  # (k, m)
            dy = pts[None, i:i + step, 1] - py
            # the operations of per_person and dipole, in their order, on x and y apart
            qx = (c * dx + s * dy) / pr.length_scale
            qy = (-s * dx + c * dy) / pr.length_scale
            r2 = qx * qx + qy * qy
            r = np.sqrt(r2)
            rc = np.maximum(r, r_min)
            with np.errstate(divide="ignore", invalid="ignore"):
                k = np.where(r > 0, pr.alpha / (r2 * rc**3), 0.0)
            if math.isfinite(radius):
                k[r > radius * inv_l] = 0.0
            mx = k * (2 * qx * qx - qy * qy)
            my = k * 3 * qx * qy
            out[i:i + step, 0] = (c * mx - s * my).sum(axis=0)
            out[i:i + step, 1] = (s * mx + c * my).sum(axis=0)
        return out

    def _truncated(self, pts: FloatArray) -> FloatArray:
        """Scene field with the cut-off: points binned in cells of side R, and each cell's
        points summed over the people within R of the cell (k-d tree query)."""
        R = self.cutoff
        if self._tree is None:
            self._tree = cKDTree(self.poses[:, :2])
        out = np.zeros((len(pts), 2))
        if len(pts) == 0:
            return out
        lo = pts.min(axis=0)
        hi = pts.max(axis=0)
        people = self.poses[:, :2]
        span = np.maximum(hi, people.max(axis=0)) - np.minimum(lo, people.min(axis=0))
        if float(np.hypot(*span)) <= R:  # nobody is beyond the cut-off from any point
            return self._sum(pts, np.arange(self.n))
        side = min(R, max(2.0, 0.25 * R))
        cell = np.floor((pts - lo) / side).astype(np.int64)
        key = cell[:, 0] * (int(cell[:, 1].max()) + 1) + cell[:, 1]
        order = np.argsort(key, kind="stable")
        bounds = np.flatnonzero(np.diff(key[order])) + 1
        for grp in np.split(order, bounds):
            c = pts[grp]
            mid = 0.5 * (c.min(axis=0) + c.max(axis=0))
            half = 0.5 * float(np.hypot(*(c.max(axis=0) - c.min(axis=0))))
            near = np.sort(np.asarray(self._tree.query_ball_point(mid, R + half), dtype=np.intp))
            # exact (no person beyond R of any point of the cell): the plain sum
            full = half + float(np.max(np.hypot(*(self.poses[near, :2] - mid).T), initial=0.0))
            out[grp] = self._sum(c, near, math.inf if full <= R else R)
        return out

    def magnitude(self, points: ArrayLike, members: ArrayLike | None = None) -> FloatArray:
        """|V| at ``points`` (m, 2): ndarray of shape (m,)."""
        v = self.at(np.asarray(points, dtype=float).reshape(-1, 2), members)
        return np.hypot(v[:, 0], v[:, 1])

    def grid(
        self, bounds: tuple[float, float, float, float], resolution: float
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Sample the scene field on a regular grid.

        Returns
        -------
        xs : ndarray of shape (nx,)
        ys : ndarray of shape (ny,)
        v : ndarray of shape (ny, nx, 2)
        """
        xmin, ymin, xmax, ymax = bounds
        xs = np.arange(xmin, xmax + 0.5 * resolution, resolution)
        ys = np.arange(ymin, ymax + 0.5 * resolution, resolution)
        gx, gy = np.meshgrid(xs, ys)
        v = self.at(np.stack([gx.ravel(), gy.ravel()], axis=1)).reshape(len(ys), len(xs), 2)
        return xs, ys, v
