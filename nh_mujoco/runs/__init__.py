"""Configured runs: the run keys, :class:`RunConfig`, ``simulate(config)`` and ``simulate_many(configs)``.

The layer just under the comparison: everything that runs a configured run (comparison, studies,
thesis, the api façade and the cli) builds on it; the layers below (kinematics ... physics) keep
taking their own option objects and never import it.
"""

from nh_mujoco.runs.config import BACKENDS, Recording, RunConfig, canonical_json, hash_id, to_plain
from nh_mujoco.runs.execute import (
    MAX_BATCH_ROWS,
    READABLE_FORMATS,
    RUN_FORMAT,
    Run,
    ideal_reference,
    simulate,
    simulate_many,
    versions,
)
from nh_mujoco.runs.keys import PARTS, RunKey, run_keys

__all__ = ["BACKENDS", "MAX_BATCH_ROWS", "PARTS", "READABLE_FORMATS", "RUN_FORMAT", "Recording", "Run", "RunConfig",
           "RunKey", "canonical_json", "hash_id", "ideal_reference", "run_keys", "simulate", "simulate_many",
           "to_plain", "versions"]
