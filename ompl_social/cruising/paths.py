"""Path geometry shared by every cruise loop: sub-goals, sampling along a path, angles.

The paper (Section II.C.3, Fig. 6) drives each plan only as far as the motion-space circle of
radius ``r_rob`` around the robot, then perceives and decides again.
"""

from __future__ import annotations

import math

import numpy as np

from ompl_social.arrays import FloatArray

__all__ = ["subgoal_on_circle", "polyline_samples", "remaining_path", "path_length"]


def path_length(path: FloatArray) -> float:
    """Euclidean length of a polyline of shape (k, 2) (0 for fewer than two points)."""
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    return float(np.hypot(*np.diff(p, axis=0).T).sum()) if len(p) > 1 else 0.0


def subgoal_on_circle(path: FloatArray, radius: float) -> tuple[FloatArray, bool]:
    """Cut ``path`` where it first leaves the circle of ``radius`` around its start.

    Returns the sub-path (start ... sub-goal), shape (m, 2), and whether the sub-goal is
    the path's end (the whole path stays inside the circle).

    Examples
    --------
    >>> sub, at_end = subgoal_on_circle(np.array([[0.0, 0.0], [4.0, 0.0]]), 1.9)
    >>> sub[-1].tolist(), at_end
    ([1.9, 0.0], False)
    """
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    c = p[0]
    for i in range(len(p) - 1):
        a, b = p[i], p[i + 1]
        if np.hypot(*(b - c)) < radius:
            continue
        # solve |a + s (b - a) - c| = radius for the s in [0, 1] where the path leaves
        d, f = b - a, a - c
        qa, qb, qc = d @ d, 2 * (f @ d), f @ f - radius * radius
        if qa <= 0:
            continue
        disc = max(qb * qb - 4 * qa * qc, 0.0)
        s = float(np.clip((-qb + math.sqrt(disc)) / (2 * qa), 0.0, 1.0))
        return np.vstack([p[: i + 1], a + s * d]), False
    return p, True


def polyline_samples(sub: FloatArray, step: float) -> tuple[FloatArray, FloatArray]:
    """Points every ``step`` m along ``sub`` (and its end), with the heading of travel.

    Examples
    --------
    >>> pts, heads = polyline_samples(np.array([[0.0, 0.0], [1.0, 0.0]]), 0.4)
    >>> pts[:, 0].round(2).tolist(), heads.tolist()
    ([0.4, 0.8, 1.0], [0.0, 0.0, 0.0])
    """
    seg = np.diff(sub, axis=0)
    lens = np.hypot(seg[:, 0], seg[:, 1])
    keep = lens > 1e-9
    seg, lens, starts = seg[keep], lens[keep], sub[:-1][keep]
    if len(seg) == 0:
        return np.zeros((0, 2)), np.zeros(0)
    cum = np.concatenate([[0.0], np.cumsum(lens)])
    total = cum[-1]
    s = np.append(np.arange(step, total, step), total)
    idx = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    u = (s - cum[idx]) / lens[idx]
    pts: FloatArray = starts[idx] + u[:, None] * seg[idx]
    heads: FloatArray = np.arctan2(seg[idx, 1], seg[idx, 0])
    return pts, heads


def remaining_path(sub: FloatArray, xy: FloatArray) -> FloatArray:
    """``sub`` from the point nearest ``xy`` on, starting at ``xy``.

    Examples
    --------
    >>> remaining_path(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]]),
    ...                np.array([1.0, 0.1])).tolist()
    [[1.0, 0.1], [2.0, 0.0], [2.0, 2.0]]
    """
    seg = np.diff(sub, axis=0)
    ap = xy[None, :] - sub[:-1]
    den = np.maximum(np.einsum("ij,ij->i", seg, seg), 1e-12)
    u = np.clip(np.einsum("ij,ij->i", ap, seg) / den, 0.0, 1.0)
    d = np.hypot(*(sub[:-1] + u[:, None] * seg - xy).T)
    i = int(np.argmin(d))
    out: FloatArray = np.vstack([xy, sub[i + 1:]])
    return out
