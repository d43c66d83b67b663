"""Ideal vs physics: one law from one initial state, run five ways, and the gap split into stages.

    from nh_mujoco.comparison import compare
    c = compare("car", "astolfi", q0_chained=[0.3, 0.4, 0.2, 0.5], t_final=15, dt=0.01)
    print(c.budget_table())
    c.save("runs/car_astolfi_cmp")    # comparison.json, overlay.png, states.png, lag_fit.png

The error budget (each stage is the previous one with one more effect):

(a) the continuous-time ideal loop (``mode="continuous"``; for a discontinuous law, which has no
    continuous-time solution in the classical sense, the sampled loop at ``dt / 10`` stands in, and the
    output says so);
(b) the sampled-data ideal loop at ``dt``: the *ideal reference*;
(c) (b) driven by the servo layer's applied command (:class:`~nh_mujoco.comparison.stages.ServoAdapter`:
    the MuJoCo run's limits, in kinematic terms);
(d) (c) with a first-order lag per input fitted to the servo layer's MuJoCo step response
    (:mod:`nh_mujoco.comparison.lag`);
(e) the MuJoCo run (``nh_mujoco.api.simulate(backend="mujoco")``).

Deviations are of the reference point (x, y) (and the heading, wrapped) on the common control grid
``t = k dt``, over the time both runs last (``compared_until``: a run that stops early, singular or
diverged, is compared up to its stop only).  For each stage: the deviation from the previous stage
(what the stage adds) and from (a).
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from nh_mujoco import api, errors, results
from nh_mujoco.comparison.lag import LagFit, fit_lag
from nh_mujoco.comparison.stages import ServoAdapter, lag_substeps, lagged_model
from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.base import controller_class
from nh_mujoco.ideal import RunResult, SimOptions
from nh_mujoco.ideal import simulate as simulate_ideal
from nh_mujoco.kinematics import get_model, wrap_angle
from nh_mujoco.physics.models import LAYOUTS
from nh_mujoco.physics.runner import build_model, steps_per_period
from nh_mujoco.physics.state import servo_plant
from nh_mujoco.servo import make_servo

STAGE_KEYS = ("a", "b", "c", "d", "e")
FINE_FACTOR = 10
"""Stage (a) of a discontinuous law: the sampled loop at ``dt / FINE_FACTOR``."""
FILES = ("comparison.json", "trajectory_ideal.csv", "trajectory_physics.csv", "overlay.png", "states.png",
         "lag_fit.png", "report.md")


@dataclasses.dataclass
class Stage:
    """One run of the budget.

    ``result``: the run on its own grid; ``t`` (K,), ``q`` (K, n) vehicle state and ``u`` (K, m) the
    input the plant was driven by (stage (d): the applied command before the lag; stage (e): the
    servo's applied command), sampled on the control grid ``k dt`` up to the run's stop.
    """

    key: str
    name: str
    label: str
    description: str
    result: RunResult
    t: np.ndarray
    q: np.ndarray
    u: np.ndarray
    config: dict[str, Any]
    extra_metrics: dict[str, Any] = dataclasses.field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        r = self.result
        return {"key": self.key, "name": self.name, "label": self.label, "description": self.description,
                "status": r.status, "stop_reason": r.stop_reason, "t_stop": r.t_stop,
                "final_error_norm": r.metrics["final_error_norm"], "settling_time": r.metrics["settling_time"],
                **self.extra_metrics}


def deviation_series(a: Stage, b: Stage, heading: str, model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, position deviation [m], heading deviation [rad], wrapped)`` of ``a`` from ``b`` over the
    time both last."""
    k = min(len(a.t), len(b.t))
    dp = np.hypot(model.get(a.q[:k], "x") - model.get(b.q[:k], "x"), model.get(a.q[:k], "y") - model.get(b.q[:k], "y"))
    dh = wrap_angle(model.get(a.q[:k], heading) - model.get(b.q[:k], heading))
    return a.t[:k], dp, dh


def deviation(a: Stage, b: Stage, heading: str, model) -> dict[str, float]:
    """Deviation of ``a`` from ``b`` over the time both last: reference-point position (max, RMS,
    final) [m], heading (max, RMS) [rad], and the whole state (max of ``|q_a - q_b|``, angles wrapped:
    steering and trailer angles included)."""
    t, dp, dh = deviation_series(a, b, heading, model)
    k = len(t)
    ds = np.linalg.norm(model.state_error(a.q[:k], b.q[:k]), axis=1)
    return {"max_position_deviation": float(dp.max()), "rms_position_deviation": float(np.sqrt(np.mean(dp ** 2))),
            "final_position_deviation": float(dp[-1]), "max_heading_deviation": float(np.abs(dh).max()),
            "rms_heading_deviation": float(np.sqrt(np.mean(dh ** 2))), "max_state_deviation": float(ds.max()),
            "compared_until": float(t[-1])}


@dataclasses.dataclass
class Comparison:
    """The five runs of one law from one initial state, their deviations and the error budget."""

    config: dict[str, Any]
    stages: dict[str, Stage]
    budget: list[dict[str, Any]]
    metrics: dict[str, Any]
    lag: LagFit
    states: Any = None     # physics.RecordedStates of the MuJoCo run (compare(record_states=...))

    @property
    def model(self):
        return get_model(self.config["vehicle"])

    def record(self) -> dict[str, Any]:
        """The comparison.json content."""
        return {"format": api.RUN_FORMAT, "config": self.config, "versions": api.versions(),
                "stages": [s.summary() | {"config": s.config} for s in self.stages.values()],
                "budget": self.budget, "metrics": self.metrics, "lag_fit": self.lag.record(),
                "files": list(FILES) + (["states.npz"] if self.states is not None else [])}

    def budget_table(self) -> str:
        """The budget as a Markdown table (position deviations in m)."""
        return budget_markdown(self.budget)

    def save(self, out, *, force: bool = False) -> Path:
        """Write ``comparison.json``, both trajectories, the PNGs, ``states.npz`` (when recorded) and
        ``report.md`` to directory ``out`` (atomically, as ``Run.save``)."""
        from nh_mujoco.comparison import plots, report
        final, tmp = results.prepare_out(out, force=force)
        try:
            text = json.dumps(results.to_jsonable(self.record()), indent=2, allow_nan=False)
            (tmp / "comparison.json").write_text(text + "\n")
            results.write_trajectory_csv(tmp / "trajectory_ideal.csv", self.stages["b"].result)
            results.write_trajectory_csv(tmp / "trajectory_physics.csv", self.stages["e"].result)
            plots.plot_overlay(self, tmp / "overlay.png")
            plots.plot_states(self, tmp / "states.png")
            plots.plot_lag_fit(self.lag, tmp / "lag_fit.png")
            if self.states is not None:
                self.states.save(tmp / "states.npz")
            report.write_report(tmp, name=str(out))
            return results.commit_out(final, tmp)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise


def budget_markdown(budget: list[dict[str, Any]]) -> str:
    """Budget rows (``Comparison.budget`` or comparison.json's ``budget``) as a Markdown table."""
    def cell(dev, key, fmt=".3g"):
        return "—" if dev is None or dev.get(key) is None else format(dev[key], fmt)

    lines = ["| stage | status | final ‖q−q*‖ | max position dev. vs previous [m] | max state dev. vs previous "
             "| max position dev. vs (a) [m] | compared until [s] |",
             "|---|---|---|---|---|---|---|"]
    for row in budget:
        prev, first = row["vs_previous"], row["vs_a"]
        err = row["final_error_norm"]
        lines.append(f"| {row['label']} | {row['status']} | {'—' if err is None else format(err, '.3g')} | "
                     f"{cell(prev, 'max_position_deviation')} | {cell(prev, 'max_state_deviation')} | "
                     f"{cell(first, 'max_position_deviation')} | {cell(prev, 'compared_until', '.4g')} |")
    return "\n".join(lines)


def _on_grid(r: RunResult, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Rows of ``r`` at ``t = k dt`` (its own grid is ``dt / step``); ``(t, q, u, step)``."""
    dt_r = float(r.t[1] - r.t[0]) if len(r.t) > 1 else dt
    step = max(int(round(dt / dt_r)), 1)
    return r.t[::step], r.q[::step], r.u[::step], step


def _stage(key, name, label, description, r: RunResult, dt: float, n: int, config, u=None, extra=None) -> Stage:
    t, q, u_grid, step = _on_grid(r, dt)
    u_grid = u_grid if u is None else u[::step]
    return Stage(key, name, label, description, r, t, q[:, :n], u_grid, config, extra or {})


def compare(vehicle: str, controller: str, q0: Any = None, *, q0_chained: Any = None,
            overrides: Mapping[str, Any] | None = None, friction: float | None = None,
            t_final: float, dt: float, lag_tau: Mapping[str, float] | None = None,
            record_states: float | None = None, **options: Any) -> Comparison:
    """Run ``controller`` on ``vehicle`` from ``q0`` (physical order; or ``q0_chained``) in the five stages
    of the error budget (module docstring) and compare them.

    ``overrides``: ``name=value`` pairs as ``nh-mujoco run --backend mujoco --set`` (gains, model
    parameters, servo limits, MJCF and physics parameters; each stage uses those that apply to it);
    ``friction``: ground mu of the MuJoCo run; ``t_final``, ``dt``: horizon and control period [s]
    (``dt`` an integer multiple of the physics timestep); ``lag_tau``: {input: tau [s]} for stage (d)
    instead of the fitted lag; ``record_states``: record the MuJoCo run's full state at this rate [Hz]
    or faster (``Comparison.states``, saved as ``states.npz`` for videos); further keyword arguments are :class:`~nh_mujoco.ideal.SimOptions`
    fields (``substeps``, ``tol``, ...) for every stage (``mode`` is set per stage).

    Raises typed errors (subclasses of ``ValueError``) for bad input before any MuJoCo run: unknown
    vehicle, law, parameter or option names, a plant without a MuJoCo model, friction < 0, a batch q0,
    a dt the physics cannot step; a q0 of the wrong shape, not finite or in a singular set (checked by
    the first, ideal, run).
    """
    model = get_model(vehicle)
    cls = controller_class(controller, vehicle)
    if vehicle not in LAYOUTS:
        raise errors.BadParameterError(f"compare needs a vehicle with a MuJoCo model ({', '.join(sorted(LAYOUTS))}); "
                                       f"{vehicle!r} is a kinematic plant only")
    SimOptions.from_kwargs(exclude=("t_final", "dt", "mode"), **options,
                           kind="comparison option (SimOptions field; mode is set per stage)")
    for label, val in (("q0", q0), ("q0_chained", q0_chained)):
        if val is not None and np.ndim(val) > 1 and np.shape(val)[0] != 1:
            raise errors.BadShapeError(f"compare takes one initial state; {label} has shape {np.shape(val)}")
    overrides = dict(overrides or {})
    groups = api.split_overrides(controller, vehicle, overrides, backend="mujoco")
    phy = api.physics_options(vehicle, groups, friction=friction)
    opt = SimOptions(t_final=t_final, dt=dt, **options)
    opt.validate()
    steps_per_period(opt.dt, phy.timestep)
    if lag_tau is not None:
        lagged_model(model, lag_tau)   # validates the names and values before anything runs
    ideal_kw = dict(gains=groups["gains"], model_params=groups["model"], **options)

    # (b) first: it converts q0 / q0_chained and checks them (shape, finiteness, singular sets)
    run_b = api.simulate(vehicle, controller, q0, q0_chained=q0_chained, t_final=t_final, dt=dt, **ideal_kw)
    q0_phys = run_b.result.q[0, 0].copy()
    run_e = api.simulate(vehicle, controller, q0, q0_chained=q0_chained, overrides=overrides, friction=friction,
                         backend="mujoco", t_final=t_final, dt=dt, record_states=record_states, **options)
    # smoothness is a property of the configured law (e.g. aicardi with a goal tolerance is not smooth)
    smooth = make_controller(controller, vehicle, gains=groups["gains"], model_params=groups["model"]).smooth
    if smooth:
        run_a = api.simulate(vehicle, controller, q0_phys, t_final=t_final, dt=dt, mode="continuous", **ideal_kw)
        a_label = "(a) continuous-time ideal"
        a_desc = ("plant and law integrated together in continuous time (solve_ivp DOP853, rtol 1e-10), "
                  "sampled at t = k dt")
    else:
        run_a = api.simulate(vehicle, controller, q0_phys, t_final=t_final, dt=dt / FINE_FACTOR, **ideal_kw)
        a_label = f"(a) ideal sampled at dt/{FINE_FACTOR}"
        a_desc = (f"the law is discontinuous ({controller} has smooth = False), so it has no classical "
                  f"continuous-time solution: the sampled-data ideal loop at dt/{FINE_FACTOR} = "
                  f"{dt / FINE_FACTOR:g} s stands in for the continuous loop")

    law_c = make_controller(controller, vehicle, gains=groups["gains"], model_params=groups["model"])
    plant = servo_plant(build_model(vehicle, phy, law_c.model_params))
    adapter_c = ServoAdapter(law_c, make_servo(plant, phy.servo))
    res_c = simulate_ideal(adapter_c, q0_phys, options=opt)
    r_c = res_c.run(0)
    periods = max(int(res_c.stop_index[0]), 1)
    sat_c = {k: int(v[0]) / periods for k, v in adapter_c.servo.counts.items()}

    lag = fit_lag(vehicle, law_c.model_params, phy, dt)   # cached; recorded even when lag_tau is given
    taus = lag.tau if lag_tau is None else dict(lag_tau)
    lmodel = lagged_model(model, taus)
    law_d = make_controller(controller, vehicle, gains=groups["gains"], model_params=groups["model"])
    adapter_d = ServoAdapter(law_d, make_servo(plant, phy.servo), model=lmodel)
    sub_d = lag_substeps(lmodel.taus, dt, opt.substeps)
    opt_d = dataclasses.replace(opt, substeps=sub_d)
    q0_d = np.concatenate([q0_phys, np.zeros(lmodel.n - model.n)])
    r_d = simulate_ideal(adapter_d, q0_d, options=opt_d).run(0)

    n = model.n
    r_e = run_e.run(0)
    applied_e = np.stack([r_e.extra[f"{name}_applied"] for name in model.input_names], axis=1)
    servo_rec = {"servo_limits": api.to_record(phy.servo), "servo_plant": dataclasses.asdict(plant)}
    stages = {
        "a": _stage("a", "continuous" if smooth else f"sampled_dt/{FINE_FACTOR}", a_label, a_desc,
                    run_a.run(0), dt, n, run_a.record()["config"]),
        "b": _stage("b", "sampled", "(b) ideal sampled at dt (reference)",
                    f"the sampled-data ideal loop at dt = {dt:g} s (zero-order hold, RK4 substeps): the ideal reference",
                    run_b.run(0), dt, n, run_b.record()["config"]),
        "c": _stage("c", "servo_limits", "(c) + servo limits",
                    "(b) with the plant driven by the servo layer's applied command (its limits in kinematic terms)",
                    r_c, dt, n, {"options": dataclasses.asdict(opt), **servo_rec},
                    extra={"servo_limited_fraction": sat_c}),
        "d": _stage("d", "lag", "(d) + fitted actuator lag",
                    "(c) with each input through a first-order lag tau fitted to the servo's MuJoCo step response "
                    f"(tau = {', '.join(f'{k} {v * 1e3:.3g} ms' for k, v in taus.items())})",
                    r_d, dt, n, {"options": dataclasses.asdict(opt_d), "lag_tau": taus,
                                 "lag_tau_source": "fitted" if lag_tau is None else "given", **servo_rec}),
        "e": _stage("e", "mujoco", "(e) MuJoCo physics",
                    "the MuJoCo closed loop through the servo layer (nh_mujoco.physics.runner)",
                    r_e, dt, n, run_e.record()["config"], u=applied_e),
    }
    heading = model.state_names[2]
    budget = []
    for i, key in enumerate(STAGE_KEYS):
        s = stages[key]
        row = s.summary()
        row["vs_previous"] = None if i == 0 else deviation(s, stages[STAGE_KEYS[i - 1]], heading, model)
        row["vs_a"] = None if i == 0 else deviation(s, stages["a"], heading, model)
        budget.append(row)

    pm = r_e.metrics
    slip_max, slip_rms = pm["max_slip_speed"], pm["rms_slip_speed"]
    metrics = {
        "physics_vs_ideal": deviation(stages["e"], stages["b"], heading, model),
        "heading_state": heading,
        "status": {k: s.result.status for k, s in stages.items()},
        "final_error_norm": {k: s.result.metrics["final_error_norm"] for k, s in stages.items()},
        "settling_time": {k: s.result.metrics["settling_time"] for k, s in stages.items()},
        "t_stop": {k: s.result.t_stop for k, s in stages.items()},
        "saturation_fraction": pm["saturation_fraction"],
        "servo_limited_fraction_ideal": sat_c,
        "slip": {"max": slip_max, "rms": slip_rms, "max_over_wheels": max(slip_max.values()),
                 "rms_max_over_wheels": max(slip_rms.values())},
        "max_normal_force_over_weight": pm["max_normal_force_over_weight"],
        "lag_tau": taus,
    }
    config = {
        "vehicle": vehicle, "controller": controller, "controller_title": cls.title,
        "q0": q0_phys.tolist(),
        "q0_chained": None if q0_chained is None else np.asarray(q0_chained, dtype=float).tolist(),
        "t_final": t_final, "dt": dt, "options": dict(options), "overrides": overrides,
        "friction": friction, "smooth_law": smooth,
        "stage_a": "continuous" if smooth else f"sampled at dt/{FINE_FACTOR}",
        "runs": {"ideal": run_b.record(), "physics": run_e.record()},
    }
    return Comparison(config, stages, budget, metrics, lag, run_e.states(0))
