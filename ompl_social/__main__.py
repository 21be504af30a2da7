import sys

from ompl_social.cli import main

sys.exit(main())
