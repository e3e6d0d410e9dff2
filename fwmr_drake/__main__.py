"""``python -m fwmr_drake``: the command line of ``run.py`` (see :mod:`fwmr_drake.cli`)."""

import sys

from fwmr_drake.cli import main

sys.exit(main())
