"""``python -m ompl_social.hardware {bridge,sim-vehicle}``: the hardware subcommands alone."""

import sys

from .cli import main

sys.exit(main())
