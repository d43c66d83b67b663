"""MuJoCo physics layer: the MJCF vehicles of ``models/`` and their run-settable parameters.

Imports flow one way: this package uses :mod:`nh_mujoco.kinematics` (parameter names and defaults);
the kinematics, controllers and ideal simulator never import it.
"""

from __future__ import annotations

from nh_mujoco.physics.models import (
    LAYOUTS,
    MODELS_DIR,
    PARAMETER_SIZES,
    PAYLOAD,
    PHYSICS_PARAMETERS,
    VEHICLES,
    Layout,
    MjcfError,
    geometry,
    layout,
    load_model,
    load_spec,
    parameter_names,
    scene_path,
    vehicle_of,
)
from nh_mujoco.physics.record import RecordedStates, StateRecorder

__all__ = ["LAYOUTS", "MODELS_DIR", "PARAMETER_SIZES", "PAYLOAD", "PHYSICS_PARAMETERS", "VEHICLES", "Layout",
           "MjcfError", "geometry", "layout",
           "load_model", "load_spec", "parameter_names", "scene_path", "vehicle_of",
           "RecordedStates", "StateRecorder"]
