"""TEST STAND-IN planner plug-in for ``bridge --navigator FILE.py:make_planner``.

Straight lines through the waypoints in $HW_TEST_WAYPOINTS ("x,y;x,y;..."), since the
online cruise is not wired to the bridge in these tests.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from hw_helpers import StraightLinePlanner


def make_planner(_scenario):
    text = os.environ.get("HW_TEST_WAYPOINTS", "2,1")
    wps = [tuple(float(v) for v in p.split(",")) for p in text.split(";")]
    return StraightLinePlanner(wps)
