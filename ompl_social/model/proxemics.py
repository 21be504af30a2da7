"""The magnetic-dipole proxemics field of people, groups and scenes.

References
----------
Mu et al., Section II.B.1, eqs 7-12. Eq 11 as printed rotates the field vector but not the
point where it is evaluated; we implement the rotated dipole (docs/design.md): the
offset is expressed in the person's frame, eqs 7-8 are evaluated there (at offset / L, the
documented length scale), and the vector is rotated back.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ompl_social.model.params import SocialParams

__all__ = ["ProxemicsField", "dipole"]

FloatArray = NDArray[np.float64]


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

    Examples
    --------
    >>> import numpy as np
    >>> f = ProxemicsField(np.array([[0.0, 0.0, np.pi / 2]]))
    >>> v = f.at(np.array([[0.0, 1.0]]))   # 1 m in front: points back at the person
    >>> bool(v[0, 1] < 0 and abs(v[0, 0]) < 1e-12)
    True
    """

    def __init__(self, poses: ArrayLike, params: SocialParams | None = None) -> None:
        p = np.asarray(poses, dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(p)):
            bad = int(np.argwhere(~np.isfinite(p))[0, 0])
            raise ValueError(f"poses must be finite; row {bad} is {p[bad].tolist()}")
        self.poses = p
        self.params = params or SocialParams()
        self._cos = np.cos(p[:, 2])
        self._sin = np.sin(p[:, 2])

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
        out: FloatArray = self.per_person(pts, members).sum(axis=0)
        return out.reshape(pts.shape[:-1] + (2,)) if pts.ndim > 1 else out.reshape(2)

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
