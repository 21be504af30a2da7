"""OMPL's validity callbacks in C++ (``ompl_social._native``) and the backend factories.

:class:`NativeValidityChecker` and :class:`NativeMotionValidator` are the C++
``osn::ValidityChecker`` / ``osn::MotionValidator`` (native/src/free_space.hpp: a port of
:class:`~ompl_social.planning.free_space.FreeSpace`'s ``is_valid``, ``clearance`` and
``segment_valid``, operation for operation), subclasses of OMPL's own bound
``StateValidityChecker`` / ``MotionValidator``, so OMPL calls them without entering Python.
They read the free space's clearance grid in place (:attr:`FreeSpace.clear_array`); the
discs and polygon edges are copied once per free space (:func:`native_free_space`).

``checkMotion(s1, s2, last_valid)`` (the overload with the last valid state) steps along
an invalid motion in pieces of at most 1 cm and reports the end of the valid prefix.

:func:`validity_checker` and :func:`motion_validator` build the callbacks of either
backend (``"native"`` by default when the extension loads, else ``"python"``:
:mod:`ompl_social.objectives.backend`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ompl_social.errors import PlanningError
from ompl_social.objectives.backend import native_module, resolve_backend
from ompl_social.planning.free_space import FreeSpace
from ompl_social.planning.validity import SocialMotionValidator, SocialValidityChecker

if TYPE_CHECKING:
    from ompl_social.planning.planning_scene import PlanningScene

__all__ = ["NativeValidityChecker", "NativeMotionValidator", "native_free_space",
           "validity_checker", "motion_validator"]

_nat = native_module()
_Checker: Any = _nat.ValidityChecker if _nat is not None else object
_Validator: Any = _nat.MotionValidator if _nat is not None else object


def native_free_space(free: FreeSpace) -> Any:
    """The C++ ``FreeSpace`` of ``free`` (built once per free space, then cached on it)."""
    if _nat is None:
        raise PlanningError("the native core (ompl_social._native) is not available")
    cached = free.native.get("space")
    if cached is not None:
        return cached
    discs = np.asarray(free.discs, dtype=float).reshape(-1)
    edges = [e for poly in free.edges for e in poly[0]]
    counts = [len(poly[0]) for poly in free.edges]
    space = _nat.FreeSpace(
        *free.bounds, free.robot_radius, discs,
        np.asarray(edges, dtype=float).reshape(-1),
        np.concatenate([[0], np.cumsum(counts, dtype=np.int64)]).astype(np.int64),
        np.asarray([poly[1] for poly in free.edges], dtype=float).reshape(-1),
        np.asarray([g for _, g in free.polygons], dtype=float).reshape(-1),
        free.clear_array, free.clear_res, free.nx, free.ny)
    free.native["space"] = space
    return space


class NativeValidityChecker(_Checker):  # type: ignore[misc]
    """State validity of a planning scene in C++ (same answers as ``SocialValidityChecker``)."""

    def __init__(self, si: Any, scene: PlanningScene) -> None:
        super().__init__(si, native_free_space(scene.free))


class NativeMotionValidator(_Validator):  # type: ignore[misc]
    """Exact straight-segment check in C++ (same answers as ``SocialMotionValidator``)."""

    def __init__(self, si: Any, scene: PlanningScene) -> None:
        super().__init__(si, native_free_space(scene.free))


def validity_checker(si: Any, scene: PlanningScene, backend: str | None = None) -> Any:
    """The state validity checker of ``backend`` (None: the default, see module docstring)."""
    if resolve_backend(backend) == "native":
        return NativeValidityChecker(si, scene)
    return SocialValidityChecker(si, scene)


def motion_validator(si: Any, scene: PlanningScene, backend: str | None = None) -> Any:
    """The motion validator of ``backend`` (None: the default, see module docstring)."""
    if resolve_backend(backend) == "native":
        return NativeMotionValidator(si, scene)
    return SocialMotionValidator(si, scene)
