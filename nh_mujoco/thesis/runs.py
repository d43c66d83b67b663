"""Running the thesis's cases: the truth-table runs (:func:`run_case`) and the figure runs, ideal and MuJoCo.

Every run of the thesis package goes through :func:`nh_mujoco.runs.simulate` here, and only here.
:class:`CaseCache` runs each distinct (vehicle, law, IC, gains, horizon) of the figure catalogue once,
in the ideal kinematic model and, for the vehicles, in MuJoCo; a q0 a backend refuses (singular at
t = 0, not realisable in MuJoCo) is kept as the message.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Callable

import numpy as np

from nh_mujoco import errors
from nh_mujoco.ideal import RunResult
from nh_mujoco.runs import RunConfig, simulate
from nh_mujoco.thesis.catalogue import DT, HORIZON, VEHICLES, Figure, ThesisIC

# --- the truth table -------------------------------------------------------------------------------

def run_case(law: str, ic: ThesisIC, t_final: float = 30.0, dt: float = 0.01) -> dict[str, Any]:
    """Run ``law`` from ``ic`` in the ideal model; a q0 in a singular set is a ``singular`` row at t = 0."""
    q0 = ic.physical()
    t_f = HORIZON.get(ic.vehicle, t_final)
    try:
        r = simulate(RunConfig.build(ic.vehicle, law, q0=q0, t_final=t_f, dt=dt)).run(0)
    except errors.SingularStateError as exc:
        return dict(status="singular", reason=f"at t=0: {exc}", err=None, settle=None, t_stop=0.0,
                    q0=q0, t_final=t_f, switch=None)
    return dict(status=r.status, reason=r.stop_reason, err=r.metrics["final_error_norm"],
                settle=r.metrics["settling_time"], t_stop=r.t_stop, q0=q0, t_final=t_f,
                switch=r.metrics.get("phase_switch_time"))


# --- the figure runs -------------------------------------------------------------------------------

@dataclasses.dataclass
class Side:
    """One backend's run of a case: the run, or why there is none (``refused``: the message)."""

    backend: str
    run: RunResult | None = None
    config: dict[str, Any] | None = None
    record: dict[str, Any] | None = None
    refused: str = ""
    seconds: float = 0.0
    xi: np.ndarray | None = None      # replayed controller states (K, k), when a figure needs them


@dataclasses.dataclass
class CaseResult:
    """The ideal run of a case and, for the vehicles, the MuJoCo run (or why there is none)."""

    key: tuple[Any, ...]
    vehicle: str
    law: str
    ic: ThesisIC
    t_final: float
    overrides: dict[str, Any]
    ideal: Side
    physics: Side | None
    physics_absent: str = ""          # why there is no MuJoCo run ("" when there is one)


def run_side(vehicle: str, law: str, q0: np.ndarray, overrides: dict[str, Any], t_final: float,
             backend: str) -> Side:
    """One run; a q0 the backend refuses (singular at t = 0, not realisable in MuJoCo)
    is a Side with the message."""
    t0 = time.perf_counter()
    side = Side(backend)
    try:
        run = simulate(RunConfig.build(vehicle, law, q0=q0, t_final=t_final, dt=DT, settings=overrides,
                                       backend=backend))
    except errors.SingularStateError as exc:
        side.refused = f"singular at t = 0: {exc}"
    except errors.BadParameterError as exc:
        if backend != "mujoco":
            raise
        side.refused = str(exc)   # "q0 = ... cannot be realised in MuJoCo: it needs ..."
    else:
        side.run, side.config = run.run(0), run.config.record(0)
        rec = run.record(0)
        rec.pop("versions", None)
        side.record = rec
    side.seconds = time.perf_counter() - t0
    return side


def side_status(side: Side | None) -> str:
    """The status of one side for a log line: the run's, or why there is none."""
    if side is None:
        return "—"
    if side.run is None:
        return "refused" if side.backend == "mujoco" else "singular at t=0"
    return side.run.status


class CaseCache:
    """Runs each distinct (vehicle, law, IC, gains, horizon) once; figures showing the same run share it.

    ``physics``: run MuJoCo for the vehicles; ``t_final``: one horizon for every run (None: the
    figures' own); ``log``: called with one line per case run."""

    def __init__(self, *, physics: bool = True, t_final: float | None = None,
                 log: Callable[[str], object] | None = None):
        self.physics = physics
        self.t_final = t_final
        self.cases: dict[tuple[Any, ...], CaseResult] = {}
        self.log = log

    def get(self, fig: Figure) -> CaseResult:
        """The case of a closed-loop figure, run on first use."""
        key = fig.case_key(self.t_final)
        if key not in self.cases:
            self.cases[key] = self._run(fig, key)
        return self.cases[key]

    def _run(self, fig: Figure, key: tuple[Any, ...]) -> CaseResult:
        t_final = fig.horizon if self.t_final is None else self.t_final
        ic = fig.thesis_ic
        q0 = ic.physical()
        overrides = dict(fig.gains)
        ideal = run_side(fig.vehicle, fig.law, q0, overrides, t_final, "kinematic")
        physics, absent = None, ""
        if fig.vehicle not in VEHICLES:
            absent = f"no MuJoCo model: {fig.vehicle} is a chapter {fig.number.split('.')[0]} plant (ideal only)"
        elif not self.physics:
            absent = "MuJoCo run skipped (--no-physics)"
        else:
            physics = run_side(fig.vehicle, fig.law, q0, overrides, t_final, "mujoco")
        res = CaseResult(key, fig.vehicle, fig.law, ic, t_final, overrides, ideal, physics, absent)
        if self.log is not None:
            self.log(f"{fig.vehicle:11s} {fig.law:22s} {ic.label[:34]:34s} ideal {side_status(ideal)} "
                     f"({ideal.seconds:.1f} s)" + (f", MuJoCo {side_status(physics)} ({physics.seconds:.1f} s)"
                                                   if physics is not None else ""))
        return res
