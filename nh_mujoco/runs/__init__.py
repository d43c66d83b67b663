"""Configured runs: the run keys, :class:`RunConfig` and ``simulate(config)``.

The layer just under the comparison: everything that runs a configured run (comparison, studies,
thesis, the api façade and the cli) builds on it; the layers below (kinematics ... physics) keep
taking their own option objects and never import it.
"""

from nh_mujoco.runs.config import BACKENDS, Recording, RunConfig, canonical_json, hash_id, to_plain
from nh_mujoco.runs.execute import READABLE_FORMATS, RUN_FORMAT, Run, ideal_reference, simulate, versions
from nh_mujoco.runs.keys import PARTS, RunKey, run_keys

__all__ = ["BACKENDS", "PARTS", "READABLE_FORMATS", "RUN_FORMAT", "Recording", "Run", "RunConfig", "RunKey",
           "canonical_json", "hash_id", "ideal_reference", "run_keys", "simulate", "to_plain", "versions"]
