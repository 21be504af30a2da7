"""Array aliases and angle wrapping shared by every stage (one home for each).

>>> round(wrap_angle(3 * math.pi / 2), 12)
-1.570796326795
>>> wrap_angles(np.array([0.0, 2 * math.pi + 0.5])).round(12).tolist()
[0.0, 0.5]
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["FloatArray", "wrap_angle", "wrap_angles"]

#: A float64 numpy array of any shape (positions (n, 2), poses (n, 3), fields, grids).
FloatArray = NDArray[np.float64]

_TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """Angle ``a`` (rad) wrapped to [-pi, pi)."""
    return (a + math.pi) % _TWO_PI - math.pi


def wrap_angles(a: NDArray[np.float64]) -> FloatArray:
    """Angles ``a`` (rad, any shape) wrapped to [-pi, pi), element-wise."""
    out: FloatArray = (np.asarray(a, dtype=float) + np.pi) % _TWO_PI - np.pi
    return out
