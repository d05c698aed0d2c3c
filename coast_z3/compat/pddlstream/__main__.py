"""``python -m coast_z3.compat.pddlstream SCRIPT [ARGS...]``: see :mod:`.run`."""

import sys

from .run import main

sys.exit(main())
