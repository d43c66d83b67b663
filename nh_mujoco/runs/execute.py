"""``simulate(config)``: a :class:`~nh_mujoco.runs.config.RunConfig` in, a finished :class:`Run` out.

The one place where a configured run meets the simulators: the ideal sampled-data / continuous loop
(:func:`nh_mujoco.ideal.simulate`) or the MuJoCo closed loop through the servo layer
(:func:`nh_mujoco.physics.runner.simulate_physics`).
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import platform
from typing import Any

from nh_mujoco.ideal import BatchResult, RunResult
from nh_mujoco.ideal import simulate as simulate_ideal
from nh_mujoco.runs.config import RunConfig

RUN_FORMAT = 2
"""Layout version of run directories (``format`` in run.json and comparison.json).  Format 2: the
config is a resolved :class:`RunConfig` record with its ``run_id``, and the comparison's stages are
named; readers accept format 1 too (:data:`READABLE_FORMATS`)."""
READABLE_FORMATS = (1, 2)


def versions() -> dict[str, str]:
    """Versions of nh_mujoco, Python and the dependencies, for the run record."""
    out = {"python": platform.python_version()}
    for dist in ("nh-mujoco", "numpy", "scipy", "matplotlib", "mujoco", "dm-control"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


@dataclasses.dataclass
class Run:
    """A finished closed-loop run (or batch) with its configuration."""

    config: RunConfig
    result: BatchResult
    recorder: Any = None     # physics.StateRecorder: the full MuJoCo states (record_states=...)
    reference: Run | None = None   # the ideal kinematic run of the same law and q0 (with_reference)

    def states(self, i: int = 0) -> Any:
        """Recorded MuJoCo states of run ``i`` (:class:`~nh_mujoco.physics.RecordedStates`), or None."""
        return None if self.recorder is None else self.recorder.states(i)

    def run(self, i: int = 0) -> RunResult:
        return self.result.run(i)

    @property
    def status(self) -> str:
        return self.run(0).status

    @property
    def metrics(self) -> dict[str, Any]:
        return self.run(0).metrics

    def record(self, i: int = 0) -> dict[str, Any]:
        """The run.json content of run ``i``: format, run-id, config, versions, verdict and metrics."""
        r = self.run(i)
        out = {"format": RUN_FORMAT, "run_id": self.config.run_id(i), "config": self.config.record(i),
               "versions": versions(), "status": r.status, "stop_reason": r.stop_reason, "t_stop": r.t_stop,
               "metrics": r.metrics}
        if self.reference is not None:
            ref = self.reference.run(i)
            out["ideal"] = {"status": ref.status, "stop_reason": ref.stop_reason, "t_stop": ref.t_stop,
                            "final_error_norm": ref.metrics["final_error_norm"]}
        return out

    def save(self, out: Any, i: int = 0, *, force: bool = False) -> Any:
        from nh_mujoco.runs import files
        return files.write_run(out, self, i, force=force)


def simulate(config: RunConfig) -> Run:
    """Run ``config``: the ideal model (backend ``kinematic``) or the MuJoCo vehicle through the servo
    layer (backend ``mujoco``; with ``config.recording``: its full states and the ideal reference)."""
    ctrl = config.make_controller()
    if config.backend != "mujoco":
        return Run(config, simulate_ideal(ctrl, config.q0, options=config.options))
    from nh_mujoco.physics.record import StateRecorder
    from nh_mujoco.physics.runner import simulate_physics
    rec = config.recording
    recorder = None if rec.record_states is None else StateRecorder(rec.record_states)
    reference = None
    if rec.with_reference:   # first: it is cheap and checks q0 (singular sets) before MuJoCo runs
        reference = simulate(ideal_reference(config))
    result = simulate_physics(ctrl, config.q0, options=config.options, physics=config.physics, recorder=recorder)
    return Run(config, result, recorder, reference)


def ideal_reference(config: RunConfig) -> RunConfig:
    """The ideal kinematic run of the same law, gains, model parameters, options and initial states."""
    return dataclasses.replace(config, backend="kinematic", physics=None, recording=type(config.recording)())
