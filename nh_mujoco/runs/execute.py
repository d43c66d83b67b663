"""``simulate(config)``: a :class:`~nh_mujoco.runs.config.RunConfig` in, a finished :class:`Run` out;
``simulate_many(configs)``: many, in as few batches as possible.

The one place where a configured run meets the simulators: the ideal sampled-data / continuous loop
(:func:`nh_mujoco.ideal.simulate`) or the MuJoCo closed loop through the servo layer
(:func:`nh_mujoco.physics.runner.simulate_physics`).
"""

from __future__ import annotations

import collections
import dataclasses
import importlib.metadata
import platform
from collections.abc import Sequence
from typing import Any

import numpy as np

from nh_mujoco.controllers.base import Controller
from nh_mujoco.controllers.goal import in_goal_frame
from nh_mujoco.controllers.grouped import grouped
from nh_mujoco.ideal import BatchResult, RunResult
from nh_mujoco.ideal import simulate as simulate_ideal
from nh_mujoco.progress import PeriodCallback
from nh_mujoco.runs.config import Recording, RunConfig

MAX_BATCH_ROWS = 64
"""Most initial states :func:`simulate_many` puts in one batch."""
RUN_FORMAT = 2
"""Layout version of run directories (``format`` in run.json and comparison.json).  Format 2: the
config is a resolved :class:`RunConfig` record with its ``run_id``, and the comparison's stages are
named; readers accept format 1 too (:data:`READABLE_FORMATS`)."""
READABLE_FORMATS = (1, 2)


def versions() -> dict[str, str]:
    """Versions of nh_mujoco, Python and the dependencies, for the run record (numba: the compiled kernels
    of the servo layer and the physics loop, nh_mujoco/jit.py)."""
    out = {"python": platform.python_version()}
    for dist in ("nh-mujoco", "numpy", "scipy", "matplotlib", "mujoco", "dm-control", "numba"):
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


def simulate(config: RunConfig, *, progress: PeriodCallback | None = None) -> Run:
    """Run ``config``: the ideal model (backend ``kinematic``) or the MuJoCo vehicle through the servo
    layer (backend ``mujoco``; with ``config.recording``: its full states and the ideal reference).
    ``progress``: told the control periods done as the run goes (``nh_mujoco.progress.Progress.update``)."""
    ctrl = config.make_controller()
    if config.backend != "mujoco":
        return Run(config, simulate_ideal(ctrl, config.q0, options=config.options, progress=progress))
    from nh_mujoco.physics.record import StateRecorder
    from nh_mujoco.physics.runner import simulate_physics
    rec = config.recording
    recorder = None if rec.record_states is None else StateRecorder(rec.record_states)
    reference = None
    if rec.with_reference:   # first: it is cheap and checks q0 (singular sets) before MuJoCo runs
        reference = simulate(ideal_reference(config))
    result = simulate_physics(ctrl, config.q0, options=config.options, physics=config.physics, recorder=recorder,
                              progress=progress)
    return Run(config, result, recorder, reference)


def ideal_reference(config: RunConfig) -> RunConfig:
    """The ideal kinematic run of the same law, gains, model parameters, options and initial states."""
    return dataclasses.replace(config, backend="kinematic", physics=None, recording=type(config.recording)())


def simulate_many(configs: Sequence[RunConfig], *, max_rows: int = MAX_BATCH_ROWS) -> list[Run]:
    """Run ``configs`` in as few batches as possible; run j is ``configs[j]``'s, bit for bit what
    ``simulate(configs[j])`` gives (its own config, status, metrics and arrays).

    Configs with the same :meth:`RunConfig.structure_key` (they differ only in q0 and, on MuJoCo, in
    friction, MJCF and payload parameters, seed and noise) share one ``simulate_physics(..., rows=...)``
    call (the ideal simulator for ``backend="kinematic"``: one vectorised batch) per chunk of whole
    configs of at most ``max_rows`` initial states (a config of more is a chunk of its own).  Configs
    that record (``record_states``, ``with_reference``) run one by one.  An error in a batch (e.g. a q0
    the vehicle cannot take) raises; run that batch's configs alone to find which."""
    if not (isinstance(max_rows, int) and max_rows >= 1):
        raise ValueError(f"max_rows must be an integer >= 1, got {max_rows!r}")
    groups: collections.OrderedDict[str, list[int]] = collections.OrderedDict()
    for j, config in enumerate(configs):
        groups.setdefault(config.structure_key(), []).append(j)
    out: list[Run | None] = [None] * len(configs)
    for members in (sub for group in groups.values() for sub in _by_singular_sets(configs, group)):
        if len(members) == 1 or configs[members[0]].recording != Recording():
            for j in members:
                out[j] = simulate(configs[j])
            continue
        for chunk in _chunks(members, [configs[j].n_runs for j in members], max_rows):
            result = _simulate_rows([configs[j] for j in chunk])
            start = 0
            for j in chunk:
                n = configs[j].n_runs
                out[j] = Run(configs[j], _rows_of(result, start, start + n))
                start += n
    return [run for run in out if run is not None]


def _by_singular_sets(configs: Sequence[RunConfig], members: list[int]) -> list[list[int]]:
    """``members`` (of one structure key) split where the law's singular sets (names, descriptions,
    domain, tolerance) differ with the gains: such rows cannot share one grouped controller
    (:func:`~nh_mujoco.controllers.grouped.grouped`), so each kind runs as a batch of its own."""
    if len({configs[j].gains for j in members}) == 1:
        return [members]
    kinds: dict[Any, list[int]] = {}
    signature: dict[Any, Any] = {}
    for j in members:
        c = configs[j]
        if c.gains not in signature:
            sets = c.law(gains=c.gains, model_params=c.model_params).singular_sets()
            signature[c.gains] = tuple((s.name, s.description, s.domain, s.tol) for s in sets)
        kinds.setdefault(signature[c.gains], []).append(j)
    return list(kinds.values())


def _chunks(members: list[int], sizes: list[int], max_rows: int) -> list[list[int]]:
    """``members`` in order, cut into chunks of at most ``max_rows`` rows (whole members)."""
    chunks: list[list[int]] = []
    rows = 0
    for j, n in zip(members, sizes, strict=True):
        if not chunks or rows + n > max_rows:
            chunks.append([])
            rows = 0
        chunks[-1].append(j)
        rows += n
    return chunks


def _simulate_rows(configs: list[RunConfig]) -> BatchResult:
    """One batch of configs of one structure key: their initial states stacked, each row its config's
    physics options."""
    first = configs[0]
    q0 = np.concatenate([c.q0 for c in configs])
    ctrl = _controller(configs)
    if first.backend != "mujoco":
        return simulate_ideal(ctrl, q0, options=first.options)
    from nh_mujoco.physics.runner import simulate_physics
    rows = [c.physics for c in configs for _ in range(c.n_runs)]
    return simulate_physics(ctrl, q0, options=first.options, physics=first.physics, rows=rows)


def _controller(configs: list[RunConfig]) -> Controller:
    """The law over the stacked rows of ``configs``: one instance, or one per distinct gains
    (:func:`nh_mujoco.controllers.grouped.grouped`), each row run with its config's gains."""
    rows_of: dict[Any, list[int]] = {}
    start = 0
    for c in configs:
        rows_of.setdefault(c.gains, []).extend(range(start, start + c.n_runs))
        start += c.n_runs
    if len(rows_of) == 1:
        return configs[0].make_controller()
    first = configs[0]
    members = [first.make_controller(gains=g, to_goal=False) for g in rows_of]
    ctrl = grouped(members, list(rows_of.values()))
    return ctrl if first.goal is None else in_goal_frame(ctrl, first.goal)


def _rows_of(result: BatchResult, start: int, stop: int) -> BatchResult:
    """Rows ``start:stop`` of a batch result, as a result of their own (copies)."""
    return dataclasses.replace(result, q=result.q[start:stop].copy(), u=result.u[start:stop].copy(),
                               stop_index=result.stop_index[start:stop].copy(),
                               status=result.status[start:stop].copy(),
                               stop_reason=list(result.stop_reason[start:stop]),
                               metrics=list(result.metrics[start:stop]),
                               extra={k: v[start:stop].copy() for k, v in result.extra.items()})
