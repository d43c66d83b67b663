"""Ideal vs physics comparison with an error budget (:func:`compare`); its regression pins on the
thesis's initial states are :mod:`nh_mujoco.thesis.golden`.

Imports flow one way: this package uses the configured runs (:mod:`nh_mujoco.runs`), the ideal
simulator, the servo layer and the physics runner; none of them imports it.
"""

from nh_mujoco.comparison.compare import (
    STAGE_KEYS,
    STAGES,
    Comparison,
    Stage,
    StageBuilder,
    StageContext,
    compare,
    deviation,
)
from nh_mujoco.comparison.lag import InputFit, LagFit, fit_lag
from nh_mujoco.comparison.stages import LaggedModel, ServoAdapter, lagged_model

__all__ = ["STAGES", "STAGE_KEYS", "Comparison", "InputFit", "LagFit", "LaggedModel", "ServoAdapter", "Stage",
           "StageBuilder", "StageContext", "compare", "deviation", "fit_lag", "lagged_model"]
