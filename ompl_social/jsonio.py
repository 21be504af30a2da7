"""Strict JSON for every file the project writes: non-finite numbers become ``null``.

A scene without people has an infinite distance to the nearest person; JSON has no
infinity, and Python's ``Infinity`` / ``NaN`` extension is not read by other tools.
"""

from __future__ import annotations

import json
import math
from typing import Any

__all__ = ["finite", "dumps"]


def finite(obj: Any) -> Any:
    """``obj`` with every non-finite float (also numpy's) replaced by None.

    Examples
    --------
    >>> finite({"d": float("inf"), "x": (1.0, float("nan"))})
    {'d': None, 'x': [1.0, None]}
    """
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    return obj


def dumps(obj: Any, indent: int | None = 2) -> str:
    """Strict JSON text of ``obj`` (see :func:`finite`).

    Examples
    --------
    >>> dumps({"d": float("inf")}, indent=None)
    '{"d": null}'
    """
    return json.dumps(finite(obj), indent=indent, allow_nan=False, default=float)
