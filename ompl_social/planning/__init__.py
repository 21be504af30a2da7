"""Motion planning on OMPL: planning scene, validity, VMD-RRT*, registry, queries.

Modules, in the order a query uses them:

``planning_scene``
    :class:`PlanningScene`, the immutable input of a query (forbidden sets, people, field).
``validity``
    The free space with its clearance grid, and OMPL's :class:`SocialValidityChecker`
    and :class:`SocialMotionValidator`.
``vmd_rrtstar``
    :class:`VMDRRTstar`, Algorithm 1 as a drop-in OMPL planner (the VMD objective itself
    is :mod:`ompl_social.objectives.vmd`).
``registry``
    :data:`PLANNERS` and the one factory :func:`make_planner`; OMPL's seed and log level.
``query``
    :func:`plan` and :func:`plan_path`.
``status``
    A query's outcome as data: :class:`PlanResult`, :class:`PlanStatus` and the
    exception :class:`PlanFailure`.
``cost``
    :class:`VMDCostModel`, the VMD cost of polylines without OMPL objects.
``validity_native``
    The checker and validator in C++ (``ompl_social._native``) and the factories that pick
    a backend (``"native"``, the default when it loads, or ``"python"``).
``simplify``
    Shortcuts and vertex moves of a returned path, kept only where valid and cheaper under
    the VMD cost (``plan_path(simplify=True)``).
"""

from ompl_social.planning.cost import VMDCostModel
from ompl_social.planning.planning_scene import PlanningScene
from ompl_social.planning.query import (
    build_setup,
    parse_goal,
    path_array,
    plan,
    plan_path,
)
from ompl_social.planning.registry import (
    PLANNERS,
    VMD_PLANNERS,
    PlannerFactory,
    make_planner,
    planner_names,
    quiet_ompl,
    resolve_planner_name,
    seed_ompl,
)
from ompl_social.planning.status import PlanFailure, PlanResult, PlanStatus
from ompl_social.planning.tiles import LazyCostGrid
from ompl_social.planning.validity import FreeSpace, SocialMotionValidator, SocialValidityChecker
from ompl_social.planning.vmd_rrtstar import DEFAULT_PLAN_SPACING, DEFAULT_RANGE, VMDRRTstar

__all__ = [
    "PlanningScene",
    "FreeSpace",
    "SocialValidityChecker",
    "SocialMotionValidator",
    "VMDRRTstar",
    "DEFAULT_RANGE",
    "DEFAULT_PLAN_SPACING",
    "PLANNERS",
    "VMD_PLANNERS",
    "PlannerFactory",
    "planner_names",
    "make_planner",
    "resolve_planner_name",
    "quiet_ompl",
    "seed_ompl",
    "PlanResult",
    "PlanStatus",
    "PlanFailure",
    "plan",
    "plan_path",
    "parse_goal",
    "build_setup",
    "path_array",
    "VMDCostModel",
    "LazyCostGrid",
]
