"""nh_mujoco: stabilising controllers for nonholonomic vehicles, ideal kinematics vs MuJoCo physics.

Architecture (imports flow one way; tests/test_architecture.py checks every module):
  kinematics <- controllers <- ideal <- servo <- physics <- runs <- comparison / rendering
  <- studies / thesis <- api (this facade) <- cli
``nh_mujoco.runs`` holds the run keys, ``RunConfig`` and ``simulate(config)``.
"""

import os as _os
import sys as _sys
from typing import TYPE_CHECKING as _TYPE_CHECKING
from typing import Any as _Any

if _TYPE_CHECKING:
    from nh_mujoco.controllers.base import Controller  # noqa: F401
    from nh_mujoco.runs import Run, RunConfig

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


def load_config(*args: _Any, **kwargs: _Any) -> "RunConfig":
    """See :func:`nh_mujoco.api.load_config`."""
    from nh_mujoco.api import load_config as _load_config
    return _load_config(*args, **kwargs)


def __getattr__(name: str) -> _Any:
    if name == "RunConfig":      # lazily: importing nh_mujoco stays light
        from nh_mujoco.runs import RunConfig
        return RunConfig
    if name == "Controller":     # the base class of every law, the shipped ones and the user's
        from nh_mujoco.controllers.base import Controller
        return Controller
    raise AttributeError(f"module 'nh_mujoco' has no attribute {name!r}")
