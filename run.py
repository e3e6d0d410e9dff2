"""Run the fwmr-drake main job or one case: ``python run.py --help``."""

import sys

from fwmr_drake.app.cli import main

if __name__ == "__main__":
    sys.exit(main())
