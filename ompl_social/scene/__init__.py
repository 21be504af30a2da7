"""Scenes: scenario files (YAML, built-ins) and one perception step over them.

``scenario`` holds the data classes and re-exports the file loader's names; it is imported
here so that it always loads before :mod:`ompl_social.scene.loader`, which builds its classes.
"""

from ompl_social.scene import scenario as scenario
