"""``python -m fwmr_drake``: the command line of ``run.py`` (see :mod:`fwmr_drake.app.cli`)."""

import sys

from fwmr_drake.app.cli import main

sys.exit(main())
