"""Feedback laws of the thesis (chapters 3-6) and literature baselines.

Controllers know nothing of MuJoCo: state in, command out (see ``base``).
Importing this package registers every law in ``REGISTRY``.
"""

from nh_mujoco.controllers import (  # noqa: F401  (registration)
    aicardi,
    aismc,
    baselines_chained,
    baselines_stop,
    ch3,
    ch4,
    sstsmc,
)
from nh_mujoco.controllers.base import REGISTRY, Controller, controller_class, make_controller

__all__ = ["REGISTRY", "Controller", "controller_class", "make_controller"]
