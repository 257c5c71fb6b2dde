"""python -m roboturb_bringup.studies: the same as ``ros2 run roboturb_bringup studies``."""

import sys

from . import main

sys.exit(main())
