"""The cruise driven by live poses (motion capture, a ROS 2 topic): the hardware bridge's
planner.

:class:`OnlineCruise` is the :class:`~ompl_social.cruising.policy.CruisePolicy` used live: a
loop calls :meth:`OnlineCruise.step` with the newest poses whenever it can and tracks the
sub-path of the command it gets back (with :func:`~ompl_social.cruising.pursuit.pure_pursuit`,
turning to :attr:`~ompl_social.cruising.policy.Command.heading` at an OOP). The decisions are
those of the simulated :func:`~ompl_social.cruising.cruise`, made by the same code.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from numpy.typing import ArrayLike

from ompl_social.cruising.options import CruiseOptions
from ompl_social.cruising.path_planner import PathPlanner
from ompl_social.cruising.policy import Command, CruisePolicy
from ompl_social.model.params import SocialParams
from ompl_social.scene.scenario import Scenario

__all__ = ["OnlineCruise"]


class OnlineCruise(CruisePolicy):
    """The Fig. 6 loop driven by live poses, one :meth:`step` per perception.

    Parameters
    ----------
    scenario : Scenario
        Map, obstacles, robot radius and parameters; its people are replaced by the live
        ones at every step.
    params : SocialParams, optional
    options : CruiseOptions, optional
        Planner, budgets and the policy's tolerances.
    planner : PathPlanner, optional
        A custom planner callable.
    arrive_radius : float, optional
        Overrides ``options.reach_tolerance``: the distance (m) from a sub-goal or OOP
        within which it counts as reached.
    replan_period : float, optional
        Overrides ``options.replan_period``: a sub-path not reached after this long (s)
        is re-planned from where the robot is.
    block_patience : float
        How long (s) to wait while the only way to the target passes through another
        group's space (``Command.blocked_by``) before giving the target up: a live loop
        cannot know whether the group will move.

    Examples
    --------
    The bridge calls ``OnlineCruise(scenario).step(robot, people, t)``; ``people`` is a
    mapping of person id to (x, y, heading), or an (n, 3) array in scenario order.
    """

    def __init__(self, scenario: Scenario, params: SocialParams | None = None,
                 options: CruiseOptions | None = None, *, planner: PathPlanner | None = None,
                 arrive_radius: float | None = None, replan_period: float | None = None,
                 block_patience: float = 60.0) -> None:
        opts = options or CruiseOptions()
        if arrive_radius is not None:
            opts = dataclasses.replace(opts, reach_tolerance=arrive_radius)
        if replan_period is not None:
            opts = dataclasses.replace(opts, replan_period=replan_period)
        super().__init__(scenario, params, opts, planner=planner, block_patience=block_patience)

    @property
    def arrive_radius(self) -> float:
        """Distance (m) within which a sub-goal or OOP counts as reached."""
        return self.options.reach_tolerance

    def step(self, robot: ArrayLike, people: Mapping[str, ArrayLike] | ArrayLike,
             t: float) -> Command:
        """Perceive the live poses and return the command to execute now.

        Parameters
        ----------
        robot : array_like of shape (3,)
            Robot x, y (m) and heading (rad) in the scenario's frame.
        people : mapping of str to (x, y, heading), or array_like of shape (n, 3)
        t : float
            Seconds since the start (monotonic).
        """
        return self.update(robot, people, t)
