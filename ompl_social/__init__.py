"""ompl-social: group-aware social navigation on OMPL.

The pipeline of Mu et al. (paper Fig. 1): cluster people into groups (eqs 1-6), model each
group's personal space as a dipole vector field (eqs 7-12), find the optimal observation
positions and gaze spaces (eqs 13-19), order the visits, and plan with VMD-RRT*.
"""

from __future__ import annotations

from .analysis import GazeSpace, SceneAnalysis, analyse_scene
from .errors import DataError, OmplSocialError, PlanningError, ScenarioError
from .geometry import Circle, Polygon
from .grouping import (
    ClusterKind,
    cluster_groups,
    cluster_kinds,
    social_relevance,
    spatial_confidence,
)
from .observation import OOP, arrive_rate, damping, gaze_centre, observation_positions
from .params import SocialParams
from .proxemics import ProxemicsField
from .scenario import Person, Robot, Scenario, Waypoint, builtin_scenarios, load_scenario

__version__ = "0.1.0"

__all__ = [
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
