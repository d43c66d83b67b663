"""``python -m nh_mujoco.studies sweep|sweep-report ...``: the study commands without the ``nh-mujoco``
entry point (same arguments, output and exit codes)."""

import sys

from nh_mujoco.studies.cli import main

if __name__ == "__main__":
    sys.exit(main())
