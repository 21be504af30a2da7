"""Optimisation objectives for OMPL planners (installed as ``ompl_social.objectives``)."""
