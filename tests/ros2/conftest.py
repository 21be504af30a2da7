"""The ROS 2 tests talk over DDS on this machine only, in a random domain per session."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from ros2_helpers import isolate_dds

# before any rclpy import: the environment is read when a context is initialised
DDS_ENV = isolate_dds()
