"""ompl-social: group-aware social navigation on OMPL.

The pipeline of Mu et al. (paper Fig. 1): cluster people into groups (eqs 1-6), model each
group's personal space as a dipole vector field (eqs 7-12), find the optimal observation
positions and gaze spaces (eqs 13-19), order the visits, and plan with VMD-RRT*.
"""

from __future__ import annotations

from ompl_social.cruising import (
    Command,
    CommandKind,
    CruiseOptions,
    CruisePolicy,
    CruiseResult,
    EndReason,
    FailureKind,
    OnlineCruise,
    PursuitConfig,
    cruise,
)
from ompl_social.cruising.tour import visit_order
from ompl_social.errors import DataError, OmplSocialError, PlanningError, ScenarioError
from ompl_social.lazy import lazy_names
from ompl_social.model.fformation import FFormationParams
from ompl_social.model.geometry import Circle, Polygon
from ompl_social.model.group_tracking import GroupTracker, TrackingParams
from ompl_social.model.grouping import (
    ClusterKind,
    cluster_groups,
    cluster_kinds,
    social_relevance,
    spatial_confidence,
)
from ompl_social.model.observation import (
    OOP,
    arrive_rate,
    damping,
    gaze_centre,
    observation_positions,
)
from ompl_social.model.params import SocialParams
from ompl_social.model.proxemics import ProxemicsField
from ompl_social.scene.analysis import GazeSpace, SceneAnalysis, analyse_scene
from ompl_social.scene.loader import builtin_scenarios, load_scenario
from ompl_social.scene.scenario import Person, Robot, Scenario, Waypoint

__version__ = "0.1.0"

#: Names served lazily (PEP 562) so that ``import ompl_social`` and the numerics stay free
#: of OMPL until a planner is asked for.
_LAZY = {
    "plan": "ompl_social.planning",
    "plan_path": "ompl_social.planning",
    "PlanResult": "ompl_social.planning",
    "PlanningScene": "ompl_social.planning",
    "VMDRRTstar": "ompl_social.planning",
    "SocialValidityChecker": "ompl_social.planning",
    "SocialMotionValidator": "ompl_social.planning",
    "PLANNERS": "ompl_social.planning",
    "PlanStatus": "ompl_social.planning",
    "PlanFailure": "ompl_social.planning",
    "VMDObjective": "ompl_social.objectives.vmd",
}


__getattr__, __dir__ = lazy_names(globals(), _LAZY)

__all__ = [
    "PLANNERS",
    "Command",
    "CommandKind",
    "FFormationParams",
    "GroupTracker",
    "TrackingParams",
    "CruisePolicy",
    "EndReason",
    "FailureKind",
    "OnlineCruise",
    "PlanFailure",
    "PlanStatus",
    "PursuitConfig",
    "CruiseOptions",
    "CruiseResult",
    "PlanResult",
    "PlanningScene",
    "SocialMotionValidator",
    "SocialValidityChecker",
    "VMDObjective",
    "VMDRRTstar",
    "cruise",
    "plan",
    "plan_path",
    "visit_order",
    "OOP",
    "Circle",
    "ClusterKind",
    "DataError",
    "GazeSpace",
    "OmplSocialError",
    "Person",
    "PlanningError",
    "Polygon",
    "ProxemicsField",
    "Robot",
    "Scenario",
    "ScenarioError",
    "SceneAnalysis",
    "SocialParams",
    "Waypoint",
    "analyse_scene",
    "arrive_rate",
    "builtin_scenarios",
    "cluster_groups",
    "cluster_kinds",
    "damping",
    "gaze_centre",
    "load_scenario",
    "observation_positions",
    "social_relevance",
    "spatial_confidence",
]
