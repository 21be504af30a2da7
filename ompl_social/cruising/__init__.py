"""The cruise among groups (paper Fig. 6): tour, policy, simulated and online loops."""

from ompl_social.cruising.loop import *  # noqa: F403
from ompl_social.cruising.loop import __all__  # noqa: F401
