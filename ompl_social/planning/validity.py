"""OMPL's validity callbacks on a planning scene's free space, in Python.

:class:`SocialValidityChecker` and :class:`SocialMotionValidator` are the ``"python"``
backend's ``ob.StateValidityChecker`` / ``ob.MotionValidator``: each call asks the scene's
:class:`~ompl_social.planning.free_space.FreeSpace` (paper Section II.C.2) for one state or
one straight segment of the robot's centre. The ``"native"`` backend's C++ versions are in
:mod:`ompl_social.planning.validity_native`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ompl import base as ob

if TYPE_CHECKING:
    from ompl_social.planning.planning_scene import PlanningScene

__all__ = ["SocialValidityChecker", "SocialMotionValidator"]


class SocialValidityChecker(ob.StateValidityChecker):  # type: ignore[misc]
    """State validity for a
    :class:`~ompl_social.planning.planning_scene.PlanningScene` (2-D states)."""

    def __init__(self, si: Any, scene: PlanningScene) -> None:
        super().__init__(si)
        self.scene = scene
        self._valid = scene.free.is_valid
        self._clearance = scene.free.clearance

    def isValid(self, state: Any) -> bool:
        return self._valid(state[0], state[1])

    def clearance(self, state: Any) -> float:
        return self._clearance(state[0], state[1])


class SocialMotionValidator(ob.MotionValidator):  # type: ignore[misc]
    """Exact straight-segment check of the robot disc against a planning scene."""

    def __init__(self, si: Any, scene: PlanningScene) -> None:
        super().__init__(si)
        self.scene = scene
        self._segment_valid = scene.free.segment_valid

    def checkMotion(self, s1: Any, s2: Any) -> bool:
        return self._segment_valid(s1[0], s1[1], s2[0], s2[1])
