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

__version__ = "0.1.0"

# MuJoCo reads MUJOCO_GL once, when it is first imported: off-screen EGL unless the user chose a
# backend (headless machines have no display for GLFW) -- only where libEGL exists, since dm_control
# insists on the backend MUJOCO_GL names. nh_mujoco.rendering falls back to OSMesa per renderer.
if _sys.platform.startswith("linux") and "MUJOCO_GL" not in _os.environ:
    import ctypes.util as _cu
    if _cu.find_library("EGL"):
        _os.environ["MUJOCO_GL"] = "egl"


if _TYPE_CHECKING:
    from nh_mujoco.api import load_config as load_config
    from nh_mujoco.api import simulate as simulate
    from nh_mujoco.controllers.base import Controller as Controller
    from nh_mujoco.runs import RunConfig as RunConfig

_LAZY = {"simulate": "nh_mujoco.api", "load_config": "nh_mujoco.api", "RunConfig": "nh_mujoco.runs",
         "Controller": "nh_mujoco.controllers.base"}
"""Names imported when first used, so that importing nh_mujoco stays light; ``nh_mujoco.simulate``
is :func:`nh_mujoco.api.simulate` itself (``help()`` shows its signature and docstring); ``Controller``
is the base class of every law, the shipped ones and the user's (docs/writing_a_controller.md)."""


def __getattr__(name: str) -> _Any:
    if name in _LAZY:
        import importlib
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'nh_mujoco' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_LAZY))
