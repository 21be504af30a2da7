"""One perception step of the pipeline (paper Fig. 1): groups -> field -> OOPs -> gaze spaces.

:func:`analyse_scene` is the single place where the stages are chained; the planner, the
cruise loop and the CLI all call it rather than re-chaining the stages.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ompl_social.model.grouping import ClusterKind, cluster_groups, cluster_kinds
from ompl_social.model.observation import OOP, observation_positions
from ompl_social.model.params import SocialParams
from ompl_social.model.proxemics import ProxemicsField
from ompl_social.scene.scenario import Scenario

__all__ = ["SceneAnalysis", "GazeSpace", "analyse_scene"]


@dataclass(frozen=True)
class GazeSpace:
    """A group's social gaze space S_SGS: the open disc (centre, radius) of eqs 17-19."""

    group: int
    centre: NDArray[np.float64]
    radius: float


@dataclass(frozen=True, eq=False)
class SceneAnalysis:
    """Everything perceived about a scene at one instant.

    Attributes
    ----------
    poses : ndarray of shape (n, 3)
    velocities : ndarray of shape (n, 2)
    labels : ndarray of shape (n,)
        Group label per person.
    kinds : dict of int to ClusterKind
    field : ProxemicsField
        Scene field V_gC of everyone.
    oops : list of list of OOP
        Ranked admissible candidates per group.
    gaze_spaces : tuple of GazeSpace
        One per group that has an OOP (from its best candidate).
    """

    scenario: Scenario
    t: float
    params: SocialParams
    poses: NDArray[np.float64]
    velocities: NDArray[np.float64]
    labels: NDArray[np.int64]
    kinds: dict[int, ClusterKind]
    field: ProxemicsField
    oops: list[list[OOP]]
    gaze_spaces: tuple[GazeSpace, ...]

    @property
    def n_groups(self) -> int:
        return len(self.oops)

    def members(self, k: int) -> NDArray[np.int64]:
        return np.flatnonzero(self.labels == k)


def analyse_scene(
    scenario: Scenario,
    t: float = 0.0,
    *,
    poses: NDArray[np.float64] | None = None,
    velocities: NDArray[np.float64] | None = None,
    robot: NDArray[np.float64] | None = None,
    params: SocialParams | None = None,
) -> SceneAnalysis:
    """Cluster, build the field, and find OOPs and gaze spaces for ``scenario`` at time ``t``.

    ``poses`` / ``velocities`` override the scenario's (e.g. perceived with noise, or live
    from motion capture); ``robot`` overrides the robot pose used to rank OOPs.
    """
    params = params or scenario.params
    p = scenario.poses(t) if poses is None else np.asarray(poses, dtype=float)
    v = scenario.velocities(t) if velocities is None else np.asarray(velocities, dtype=float)
    labels = cluster_groups(p, params, velocities=v)
    kinds = cluster_kinds(labels, v, params)
    field = ProxemicsField(p, params)
    oops = observation_positions(p, labels, params,
                                 robot=scenario.robot_pose if robot is None else robot,
                                 scenario=scenario)
    gaze = tuple(GazeSpace(k, c[0].gaze_centre, c[0].gaze_radius)
                 for k, c in enumerate(oops) if c)
    return SceneAnalysis(scenario, float(t), params, p, v, labels, kinds, field, oops, gaze)
