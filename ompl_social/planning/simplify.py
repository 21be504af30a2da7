"""Shortcuts and smoothing of a returned path under the VMD objective.

OMPL's ``PathSimplifier`` shortens paths (fewer, straighter edges); under the VMD cost a
shorter path can be dearer (it cuts closer to people), so :func:`vmd_shortcuts` accepts a
shortcut only when the straight edge is valid *and* cheaper than the part of the path it
replaces. From each kept vertex it tries the farthest later vertex first; passes repeat
until none changes the path. The cost never rises and the path stays valid (each new edge
is checked exactly by the motion validator's geometry), so it is a safe post-processing
step for any planner's path. :func:`vmd_smooth` then moves interior vertices (pattern
search: eight directions, the step halved when none helps) where that lowers the cost of
their two edges and both stay valid; :func:`vmd_simplify` chains shortcuts, subdivision of
long edges, smoothing and shortcuts again.

Examples
--------
>>> import numpy as np
>>> path = np.array([[0.0, 0.0], [1.0, 0.1], [2.0, 0.0]])
>>> length = lambda a, b: float(np.hypot(*(b - a)))
>>> vmd_shortcuts(path, length, lambda a, b: True).tolist()
[[0.0, 0.0], [2.0, 0.0]]
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ompl_social.arrays import FloatArray

__all__ = ["vmd_shortcuts", "vmd_smooth", "vmd_simplify"]

Point = NDArray[np.float64]


def vmd_shortcuts(path: ArrayLike, edge_cost: Callable[[Point, Point], float],
                  segment_valid: Callable[[Point, Point], bool], passes: int = 4,
                  rel_gain: float = 1e-9) -> FloatArray:
    """``path`` (k, 2) with every valid shortcut that lowers its cost (module docstring).

    Parameters
    ----------
    path : array_like of shape (k, 2)
    edge_cost : callable
        Cost of the straight edge a -> b (e.g. the VMD objective's ``edge_cost``).
    segment_valid : callable
        Whether the straight motion a -> b is valid (the motion validator's test).
    passes : int
        At most this many passes over the path.
    rel_gain : float
        A shortcut must be cheaper by this fraction of the part it replaces (so rounding
        never accepts one).
    """
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    for _ in range(max(1, int(passes))):
        n = len(p)
        if n < 3:
            break
        seg = np.array([edge_cost(p[k], p[k + 1]) for k in range(n - 1)])
        prefix = np.concatenate([[0.0], np.cumsum(seg)])
        keep = [0]
        i = 0
        while i < n - 1:
            nxt = i + 1
            for j in range(n - 1, i + 1, -1):
                old = prefix[j] - prefix[i]
                if edge_cost(p[i], p[j]) < old * (1.0 - rel_gain) and segment_valid(p[i], p[j]):
                    nxt = j
                    break
            keep.append(nxt)
            i = nxt
        if len(keep) == n:
            break
        p = p[keep]
    return p


#: The eight unit directions of :func:`vmd_smooth`'s pattern search.
_DIRS = np.array([[1, 0], [-1, 0], [0, 1], [0, -1], [1, 1], [1, -1], [-1, 1], [-1, -1]],
                 dtype=float) / np.array([1, 1, 1, 1, 2**0.5, 2**0.5, 2**0.5, 2**0.5])[:, None]


def vmd_smooth(path: ArrayLike, edge_cost: Callable[[Point, Point], float],
               segment_valid: Callable[[Point, Point], bool], step: float = 0.2,
               min_step: float = 0.0125, rel_gain: float = 1e-9) -> FloatArray:
    """Move interior vertices of ``path`` while that lowers the cost (module docstring).

    The end points stay. A move is kept only when both edges at the vertex stay valid and
    their cost drops by more than ``rel_gain``; the step starts at ``step`` m and halves
    after a sweep without a move, down to ``min_step``.
    """
    p = np.array(path, dtype=float).reshape(-1, 2)
    h = float(step)
    while h >= min_step and len(p) > 2:
        moved = False
        for i in range(1, len(p) - 1):
            a, b = p[i - 1], p[i + 1]
            best = edge_cost(a, p[i]) + edge_cost(p[i], b)
            for d in _DIRS:
                q = p[i] + h * d
                c = edge_cost(a, q) + edge_cost(q, b)
                if c < best * (1.0 - rel_gain) and segment_valid(a, q) and segment_valid(q, b):
                    p[i] = q
                    best = c
                    moved = True
        if not moved:
            h *= 0.5
    return p


def _subdivide(p: FloatArray, longest: float) -> FloatArray:
    """``p`` with edges longer than ``longest`` cut into equal pieces."""
    out = [p[:1]]
    for a, b in zip(p[:-1], p[1:], strict=True):
        k = max(1, int(np.ceil(np.hypot(*(b - a)) / longest)))
        t = (np.arange(1, k + 1) / k)[:, None]
        out.append(a + t * (b - a))
    return np.concatenate(out)


def vmd_simplify(path: ArrayLike, edge_cost: Callable[[Point, Point], float],
                 segment_valid: Callable[[Point, Point], bool],
                 longest: float = 0.5) -> FloatArray:
    """Shortcuts, edges cut to ``longest`` m, smoothing, shortcuts (module docstring).

    Each step keeps the path valid and never raises its cost; the result is never dearer
    than ``path`` (checked: the input is returned otherwise).
    """
    p0 = np.asarray(path, dtype=float).reshape(-1, 2)
    p = vmd_shortcuts(p0, edge_cost, segment_valid)
    p = vmd_smooth(_subdivide(p, longest), edge_cost, segment_valid)
    p = vmd_shortcuts(p, edge_cost, segment_valid)

    def cost(q: FloatArray) -> float:
        return float(sum(edge_cost(q[k], q[k + 1]) for k in range(len(q) - 1)))

    return p if cost(p) <= cost(p0) else p0
