"""Motion planning on OMPL: planning scene, validity, VMD-RRT*, registry, queries."""

from ompl_social.planning.query import *  # noqa: F403
from ompl_social.planning.query import __all__  # noqa: F401
