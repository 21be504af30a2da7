"""The social model (paper Section II.A-B): parameters, geometry, groups, fields, OOPs.

Pure numerics on numpy / scipy; nothing here imports OMPL.
"""
