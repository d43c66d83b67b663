"""nh_mujoco: stabilising controllers for nonholonomic vehicles, ideal kinematics vs MuJoCo physics.

Architecture (imports flow one way, left to right):
  kinematics  (models, chained forms)  <-  controllers  <-  ideal (simulator)  <-  api / cli / results
The physics side (servo layer, MuJoCo runner, comparison, rendering, studies) builds on these and is
never imported by them.
"""

import os as _os
import sys as _sys
from typing import TYPE_CHECKING as _TYPE_CHECKING
from typing import Any as _Any

if _TYPE_CHECKING:
    from nh_mujoco.api import Run

__version__ = "0.1.0"

# MuJoCo reads MUJOCO_GL once, when it is first imported: off-screen EGL unless the user chose a
# backend (headless machines have no display for GLFW) -- only where libEGL exists, since dm_control
# insists on the backend MUJOCO_GL names. nh_mujoco.rendering falls back to OSMesa per renderer.
if _sys.platform.startswith("linux") and "MUJOCO_GL" not in _os.environ:
    import ctypes.util as _cu
    if _cu.find_library("EGL"):
        _os.environ["MUJOCO_GL"] = "egl"


def simulate(*args: _Any, **kwargs: _Any) -> "Run":
    """See :func:`nh_mujoco.api.simulate`."""
    from nh_mujoco.api import simulate as _simulate
    return _simulate(*args, **kwargs)
