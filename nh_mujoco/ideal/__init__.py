"""The ideal (kinematic) closed-loop simulator."""

from nh_mujoco.ideal.sim import (
    STATUSES,
    BatchResult,
    RunResult,
    SimOptions,
    classify,
    simulate,
    verdict_error,
    verdict_rule,
)

__all__ = ["STATUSES", "BatchResult", "RunResult", "SimOptions", "classify", "simulate", "verdict_error",
           "verdict_rule"]
