"""Ideal vs physics: one law from one initial state, run five ways, and the gap split into named stages.

    from nh_mujoco.comparison import compare
    c = compare("car", "astolfi", q0_chained=[0.3, 0.4, 0.2, 0.5], t_final=15, dt=0.01)
    print(c.budget_table())
    c.save("runs/car_astolfi_cmp")    # comparison.json, overlay.png, states.png, lag_fit.png

The error budget (each stage is the previous one with one more effect; :data:`STAGES`, keys
:data:`STAGE_KEYS`):

``ideal_fine``
    the continuous-time ideal loop (``mode="continuous"``; for a discontinuous law, which has no
    continuous-time solution in the classical sense, the sampled loop at ``dt / 10`` stands in, and
    the label, description and ``config["ideal_fine"]`` say so);
``ideal``
    the sampled-data ideal loop at ``dt``: the *ideal reference*;
``servo_limits``
    the ideal reference driven by the servo layer's applied command
    (:class:`~nh_mujoco.comparison.stages.ServoAdapter`: the MuJoCo run's limits, in kinematic terms);
``actuator_lag``
    ``servo_limits`` with a first-order lag per input fitted to the servo layer's MuJoCo step response
    (:mod:`nh_mujoco.comparison.lag`);
``mujoco``
    the MuJoCo run (:func:`nh_mujoco.runs.simulate` of a config with backend ``mujoco``).

Each stage is a :class:`StageBuilder` (key, label, description, build function) that builds its run
from a shared :class:`StageContext` (the vehicle, law, sorted overrides, physics and simulation
options, q0, and the stages built before it); :func:`compare` loops over :data:`STAGES`.

Deviations are of the reference point (x, y) (and the heading, wrapped) on the common control grid
``t = k dt``, over the time both runs last (``compared_until``: a run that stops early, singular or
diverged, is compared up to its stop only).  For each stage: the deviation from the previous stage
(what the stage adds, ``vs_previous``) and from the first, ``ideal_fine`` (``vs_ideal_fine``).
"""

from __future__ import annotations

import dataclasses
import json
import shutil
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from nh_mujoco import errors
from nh_mujoco.comparison.fileformat import VS_FIRST
from nh_mujoco.comparison.lag import LagFit, fit_lag
from nh_mujoco.comparison.stages import ServoAdapter, lag_substeps, lagged_model
from nh_mujoco.controllers.base import Controller
from nh_mujoco.ideal import RunResult, SimOptions
from nh_mujoco.ideal import simulate as simulate_ideal
from nh_mujoco.kinematics import Model, get_model, wrap_angle
from nh_mujoco.physics.models import LAYOUTS
from nh_mujoco.physics.runner import PhysicsOptions, build_model
from nh_mujoco.physics.state import servo_plant
from nh_mujoco.runs import RUN_FORMAT, Run, RunConfig, files, ideal_reference, simulate, to_plain, versions
from nh_mujoco.servo import ServoPlant, make_servo

FINE_FACTOR = 10
"""Stage ``ideal_fine`` of a discontinuous law: the sampled loop at ``dt / FINE_FACTOR``."""
REFERENCE, PHYSICS = "ideal", "mujoco"
"""The ideal reference and the MuJoCo run among the stages (the two runs of a video)."""
FILES = ("comparison.json", "trajectory_ideal.csv", "trajectory_physics.csv", "overlay.png", "states.png",
         "lag_fit.png", "report.md")


# --- stages -------------------------------------------------------------------------------------


@dataclasses.dataclass
class Stage:
    """One run of the budget.

    ``key``: the stage's stable name (:data:`STAGE_KEYS`); ``name``: what was run, the key except for
    ``ideal_fine`` (``continuous`` or ``sampled_dt/10``); ``result``: the run on its own grid; ``t``
    (K,), ``q`` (K, n) vehicle state and ``u`` (K, m) the input the plant was driven by (stage
    ``actuator_lag``: the applied command before the lag; stage ``mujoco``: the servo's applied
    command), sampled on the control grid ``k dt`` up to the run's stop.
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


def deviation_series(a: Stage, b: Stage, heading: str, model: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, position deviation [m], heading deviation [rad], wrapped)`` of ``a`` from ``b`` over the
    time both last."""
    k = min(len(a.t), len(b.t))
    dp = np.hypot(model.get(a.q[:k], "x") - model.get(b.q[:k], "x"), model.get(a.q[:k], "y") - model.get(b.q[:k], "y"))
    dh = wrap_angle(model.get(a.q[:k], heading) - model.get(b.q[:k], heading))
    return a.t[:k], dp, dh


def deviation(a: Stage, b: Stage, heading: str, model: Model) -> dict[str, float]:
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
class StageContext:
    """What the stage builders share.

    ``config``: the MuJoCo run of the comparison (:class:`~nh_mujoco.runs.RunConfig`, one initial
    state); ``reference``: its ideal sampled loop at ``dt`` (run when the context is made: it checks
    the initial state, singular sets included); ``stages``: the stages built so far, in budget order;
    ``runs``: the runs of the stages that are configured runs (their records go into comparison.json);
    ``lag``: the lag fit (set by stage ``actuator_lag``).
    """

    config: RunConfig
    lag_tau: Mapping[str, float] | None
    reference: Run
    stages: dict[str, Stage] = dataclasses.field(default_factory=dict)
    runs: dict[str, Run] = dataclasses.field(default_factory=dict)
    lag: LagFit | None = None
    _plant: ServoPlant | None = None

    @property
    def vehicle(self) -> str:
        return self.config.vehicle

    @property
    def controller(self) -> str:
        return self.config.controller

    @property
    def model(self) -> Model:
        return get_model(self.config.vehicle)

    @property
    def physics(self) -> PhysicsOptions:
        phy: PhysicsOptions = self.config.physics
        return phy

    @property
    def opt(self) -> SimOptions:
        return self.config.options

    @property
    def dt(self) -> float:
        return self.opt.dt

    @property
    def smooth(self) -> bool:
        """Smoothness is a property of the configured law (e.g. aicardi with a goal tolerance is not smooth)."""
        return bool(self.make_law().smooth)

    @property
    def q0_phys(self) -> np.ndarray:
        """The initial state in physical order."""
        return np.array(self.config.q0[0], dtype=float)

    def ideal(self, **options: Any) -> RunConfig:
        """The ideal run of the comparison's law, gains, model parameters and q0 with changed options."""
        ref = ideal_reference(self.config)
        return dataclasses.replace(ref, options=dataclasses.replace(ref.options, **options))

    def make_law(self) -> Controller:
        """A fresh instance of the law with the comparison's gains and model parameters."""
        return self.config.make_controller()

    def plant(self, law: Controller) -> ServoPlant:
        """The servo plant measured from the compiled MuJoCo model (made once)."""
        if self._plant is None:
            self._plant = servo_plant(build_model(self.vehicle, self.physics, law.model_params))
        return self._plant

    def servo_record(self, law: Controller) -> dict[str, Any]:
        return {"servo_limits": to_plain(self.physics.servo), "servo_plant": dataclasses.asdict(self.plant(law))}


@dataclasses.dataclass
class Built:
    """What a stage's build function returns: the run and its configuration record; ``u``: the input
    the plant was driven by on the run's own grid (default: ``result.u``); ``name``, ``label``,
    ``description``: this run's, where they differ from the builder's; ``extra``: further metrics of
    the stage's budget row."""

    result: RunResult
    config: dict[str, Any]
    u: np.ndarray | None = None
    name: str | None = None
    label: str | None = None
    description: str | None = None
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class StageBuilder:
    """One stage of the budget: its stable ``key``, human ``label`` and ``description``, and ``build``
    (context -> :class:`Built`).  Calling the builder builds the stage on the control grid."""

    key: str
    label: str
    description: str
    build: Callable[[StageContext], Built]

    def __call__(self, ctx: StageContext) -> Stage:
        b = self.build(ctx)
        t, q, u, step = _on_grid(b.result, ctx.dt)
        if b.u is not None:
            u = b.u[::step]
        return Stage(self.key, b.name or self.key, b.label or self.label, b.description or self.description,
                     b.result, t, q[:, :ctx.model.n], u, b.config, b.extra)


def _on_grid(r: RunResult, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Rows of ``r`` at ``t = k dt`` (its own grid is ``dt / step``); ``(t, q, u, step)``."""
    dt_r = float(r.t[1] - r.t[0]) if len(r.t) > 1 else dt
    step = max(int(round(dt / dt_r)), 1)
    return r.t[::step], r.q[::step], r.u[::step], step


def _build_ideal_fine(ctx: StageContext) -> Built:
    dt = ctx.dt
    if ctx.smooth:
        run = simulate(ctx.ideal(mode="continuous"))
        return Built(run.run(0), run.record()["config"], name="continuous", label="continuous-time ideal",
                     description="plant and law integrated together in continuous time (solve_ivp DOP853, "
                                 "rtol 1e-10), sampled at t = k dt")
    run = simulate(ctx.ideal(dt=dt / FINE_FACTOR))
    return Built(run.run(0), run.record()["config"], name=f"sampled_dt/{FINE_FACTOR}",
                 label=f"ideal sampled at dt/{FINE_FACTOR}",
                 description=f"the law is discontinuous ({ctx.controller} has smooth = False), so it has no "
                             f"classical continuous-time solution: the sampled-data ideal loop at "
                             f"dt/{FINE_FACTOR} = {dt / FINE_FACTOR:g} s stands in for the continuous loop")


def _build_ideal(ctx: StageContext) -> Built:
    ctx.runs[REFERENCE] = ctx.reference
    return Built(ctx.reference.run(0), ctx.reference.record()["config"],
                 description=f"the sampled-data ideal loop at dt = {ctx.dt:g} s (zero-order hold, RK4 substeps): "
                             "the ideal reference")


def _build_servo_limits(ctx: StageContext) -> Built:
    law = ctx.make_law()
    adapter = ServoAdapter(law, make_servo(ctx.plant(law), ctx.physics.servo))
    res = simulate_ideal(adapter, ctx.q0_phys, options=ctx.opt)
    periods = max(int(res.stop_index[0]), 1)
    limited = {k: int(v[0]) / periods for k, v in adapter.servo.counts.items()}
    return Built(res.run(0), {"options": dataclasses.asdict(ctx.opt), **ctx.servo_record(law)},
                 extra={"servo_limited_fraction": limited})


def _build_actuator_lag(ctx: StageContext) -> Built:
    law = ctx.make_law()
    ctx.lag = fit_lag(ctx.vehicle, law.model_params, ctx.physics, ctx.dt)  # cached; recorded even when lag_tau is given
    taus = ctx.lag.tau if ctx.lag_tau is None else dict(ctx.lag_tau)
    lmodel = lagged_model(ctx.model, taus)
    adapter = ServoAdapter(law, make_servo(ctx.plant(law), ctx.physics.servo), model=lmodel)
    opt = dataclasses.replace(ctx.opt, substeps=lag_substeps(lmodel.taus, ctx.dt, ctx.opt.substeps))
    q0 = np.concatenate([ctx.q0_phys, np.zeros(lmodel.n - ctx.model.n)])
    r = simulate_ideal(adapter, q0, options=opt).run(0)
    config = {"options": dataclasses.asdict(opt), "lag_tau": taus,
              "lag_tau_source": "fitted" if ctx.lag_tau is None else "given", **ctx.servo_record(law)}
    return Built(r, config, description="the servo-limited ideal loop with each input through a first-order lag "
                                        "tau fitted to the servo's MuJoCo step response (tau = "
                                        + ", ".join(f"{k} {v * 1e3:.3g} ms" for k, v in taus.items()) + ")")


def _build_mujoco(ctx: StageContext) -> Built:
    run = simulate(ctx.config)
    ctx.runs[PHYSICS] = run
    r = run.run(0)
    applied = np.stack([r.extra[f"{name}_applied"] for name in ctx.model.input_names], axis=1)
    return Built(r, run.record()["config"], u=applied)


STAGES: tuple[StageBuilder, ...] = (
    StageBuilder("ideal_fine", "continuous / fine ideal",
                 "the continuous-time ideal loop, or for a discontinuous law the sampled loop at dt/10",
                 _build_ideal_fine),
    StageBuilder(REFERENCE, "ideal sampled at dt (reference)",
                 "the sampled-data ideal loop at dt: the ideal reference", _build_ideal),
    StageBuilder("servo_limits", "+ servo limits",
                 "the ideal reference with the plant driven by the servo layer's applied command (its limits "
                 "in kinematic terms)", _build_servo_limits),
    StageBuilder("actuator_lag", "+ fitted actuator lag",
                 "the servo-limited ideal loop with each input through a first-order lag fitted to the servo's "
                 "MuJoCo step response", _build_actuator_lag),
    StageBuilder(PHYSICS, "MuJoCo physics",
                 "the MuJoCo closed loop through the servo layer (nh_mujoco.physics.runner)", _build_mujoco),
)
"""The error budget, in order: each stage adds one effect to the one before it."""
STAGE_KEYS = tuple(b.key for b in STAGES)


@dataclasses.dataclass
class Comparison:
    """The five runs of one law from one initial state, their deviations and the error budget;
    ``stages`` keyed by :data:`STAGE_KEYS`."""

    config: dict[str, Any]
    stages: dict[str, Stage]
    budget: list[dict[str, Any]]
    metrics: dict[str, Any]
    lag: LagFit
    states: Any = None     # physics.RecordedStates of the MuJoCo run (compare(record_states=...))

    @property
    def model(self) -> Model:
        return get_model(self.config["vehicle"])

    def record(self) -> dict[str, Any]:
        """The comparison.json content."""
        return {"format": RUN_FORMAT, "config": self.config, "versions": versions(),
                "stages": [s.summary() | {"config": s.config} for s in self.stages.values()],
                "budget": self.budget, "metrics": self.metrics, "lag_fit": self.lag.record(),
                "files": list(FILES) + (["states.npz"] if self.states is not None else [])}

    def budget_table(self) -> str:
        """The budget as a Markdown table (position deviations in m)."""
        return budget_markdown(self.budget)

    def save(self, out: Path | str, *, force: bool = False) -> Path:
        """Write ``comparison.json``, both trajectories, the PNGs, ``states.npz`` (when recorded) and
        ``report.md`` to directory ``out`` (atomically, as ``Run.save``)."""
        from nh_mujoco.comparison import plots, report
        final, tmp = files.prepare_out(out, force=force)
        try:
            text = json.dumps(files.to_jsonable(self.record()), indent=2, allow_nan=False)
            (tmp / "comparison.json").write_text(text + "\n")
            files.write_trajectory_csv(tmp / "trajectory_ideal.csv", self.stages[REFERENCE].result)
            files.write_trajectory_csv(tmp / "trajectory_physics.csv", self.stages[PHYSICS].result)
            plots.plot_overlay(self, tmp / "overlay.png")
            plots.plot_states(self, tmp / "states.png")
            plots.plot_lag_fit(self.lag, tmp / "lag_fit.png")
            if self.states is not None:
                self.states.save(tmp / "states.npz")
            report.write_report(tmp, name=str(out))
            return files.commit_out(final, tmp)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise


def budget_markdown(budget: list[dict[str, Any]]) -> str:
    """Budget rows (``Comparison.budget`` or comparison.json's ``budget``, format 2) as a Markdown table."""
    def cell(dev: dict[str, Any] | None, key: str, fmt: str = ".3g") -> str:
        return "—" if dev is None or dev.get(key) is None else format(dev[key], fmt)

    lines = ["| stage | run | status | final ‖q−q*‖ | max position dev. vs previous [m] | max state dev. vs previous "
             "| max position dev. vs ideal_fine [m] | compared until [s] |",
             "|---|---|---|---|---|---|---|---|"]
    for row in budget:
        prev, first = row["vs_previous"], row[VS_FIRST]
        err = row["final_error_norm"]
        lines.append(f"| {row['key']} | {row['label']} | {row['status']} | "
                     f"{'—' if err is None else format(err, '.3g')} | "
                     f"{cell(prev, 'max_position_deviation')} | {cell(prev, 'max_state_deviation')} | "
                     f"{cell(first, 'max_position_deviation')} | {cell(prev, 'compared_until', '.4g')} |")
    return "\n".join(lines)


def _context(config: RunConfig, lag_tau: Mapping[str, float] | None) -> StageContext:
    """The shared context of the stage builders; checks every input before any MuJoCo run (compare)."""
    if config.vehicle not in LAYOUTS:
        raise errors.BadParameterError(f"compare needs a vehicle with a MuJoCo model ({', '.join(sorted(LAYOUTS))}); "
                                       f"{config.vehicle!r} is a kinematic plant only")
    if config.backend != "mujoco":
        raise errors.BadParameterError("compare compares a MuJoCo run with its ideal references: give a config "
                                       "with backend 'mujoco'")
    if config.n_runs != 1:
        label = "q0" if config.q0_chained is None else "q0_chained"
        raise errors.BadShapeError(f"compare takes one initial state; {label} has shape "
                                   f"{np.shape(config.q0 if config.q0_chained is None else config.q0_chained)}")
    if config.options.mode != "sampled":
        raise errors.BadParameterError("compare sets the mode per stage: give a config with mode 'sampled'")
    if lag_tau is not None:
        lagged_model(get_model(config.vehicle), lag_tau)   # validates the names and values before anything runs
    # the reference first: it checks the initial state (singular sets) before MuJoCo runs
    reference = simulate(ideal_reference(config))
    return StageContext(config, lag_tau, reference)


def compare(config: RunConfig | str, controller: str | None = None, q0: Any = None, *, q0_chained: Any = None,
            overrides: Mapping[str, Any] | None = None, friction: float | None = None,
            lag_tau: Mapping[str, float] | None = None, record_states: float | None = None,
            **options: Any) -> Comparison:
    """Run a MuJoCo run's law in the five stages of the error budget (module docstring) and compare them.

    ``config``: the MuJoCo run (:class:`~nh_mujoco.runs.RunConfig`, backend ``mujoco``, one initial
    state); or the vehicle's name, with ``controller``, ``q0`` (physical order; or ``q0_chained``),
    ``overrides`` (run keys as ``nh-mujoco run --backend mujoco --set``: gains, model parameters, servo
    limits, MJCF and physics parameters; each stage uses those that apply to it), ``friction`` (ground
    mu of the MuJoCo run), ``record_states`` (record the MuJoCo run's full state at this rate [Hz] or
    faster: ``Comparison.states``, saved as ``states.npz`` for videos) and further
    :class:`~nh_mujoco.ideal.SimOptions` fields (``t_final``, ``dt``, ``substeps``, ``tol``, ...; ``mode``
    is set per stage).  ``lag_tau``: {input: tau [s]} for stage ``actuator_lag`` instead of the fitted lag.

    Raises typed errors (subclasses of ``ValueError``) for bad input before any MuJoCo run: unknown
    vehicle, law, parameter or option names, a plant without a MuJoCo model, friction < 0, a batch q0,
    a dt the physics cannot step; a q0 of the wrong shape, not finite or in a singular set.
    """
    if not isinstance(config, RunConfig):
        SimOptions.from_kwargs(exclude=("mode",), **options,
                               kind="comparison option (SimOptions field; mode is set per stage)")
        if controller is None:
            raise errors.BadParameterError("compare needs a vehicle and a controller (or a RunConfig)")
        config = RunConfig.build(config, controller, q0=q0, q0_chained=q0_chained, backend="mujoco",
                                 settings=overrides, friction=friction, record_states=record_states, **options)
    ctx = _context(config, lag_tau)
    for builder in STAGES:
        ctx.stages[builder.key] = builder(ctx)
    stages, model = ctx.stages, ctx.model
    heading = model.state_names[2]
    first = stages[STAGE_KEYS[0]]
    budget = []
    prev: Stage | None = None
    for s in stages.values():
        row = s.summary()
        row["vs_previous"] = None if prev is None else deviation(s, prev, heading, model)
        row[VS_FIRST] = None if prev is None else deviation(s, first, heading, model)
        budget.append(row)
        prev = s

    assert ctx.lag is not None
    phys = stages[PHYSICS]
    pm = phys.result.metrics
    slip_max, slip_rms = pm["max_slip_speed"], pm["rms_slip_speed"]
    metrics = {
        "physics_vs_ideal": deviation(phys, stages[REFERENCE], heading, model),
        "heading_state": heading,
        "status": {k: s.result.status for k, s in stages.items()},
        "final_error_norm": {k: s.result.metrics["final_error_norm"] for k, s in stages.items()},
        "settling_time": {k: s.result.metrics["settling_time"] for k, s in stages.items()},
        "t_stop": {k: s.result.t_stop for k, s in stages.items()},
        "saturation_fraction": pm["saturation_fraction"],
        "servo_limited_fraction_ideal": stages["servo_limits"].extra_metrics["servo_limited_fraction"],
        "slip": {"max": slip_max, "rms": slip_rms, "max_over_wheels": max(slip_max.values()),
                 "rms_max_over_wheels": max(slip_rms.values())},
        "max_normal_force_over_weight": pm["max_normal_force_over_weight"],
        "lag_tau": stages["actuator_lag"].config["lag_tau"],
    }
    record = _comparison_config(ctx)
    return Comparison(record, stages, budget, metrics, ctx.lag, ctx.runs[PHYSICS].states(0))


def _comparison_config(ctx: StageContext) -> dict[str, Any]:
    """comparison.json's ``config``: the run keys set away from their defaults, and the full records of the
    ideal reference and the MuJoCo run (``nh-mujoco compare --config`` replays the latter)."""
    cfg = ctx.config
    keys = cfg.keys()
    changed = {k: v for k, v in cfg.settings().items()
               if v != to_plain(keys[k].default) and keys[k].part != "options"}
    return {"vehicle": cfg.vehicle, "controller": cfg.controller, "controller_title": cfg.law.title,
            "goal": None if cfg.goal is None else list(cfg.goal),
            "run_id": cfg.run_id(), "q0": ctx.q0_phys.tolist(),
            "q0_chained": None if cfg.q0_chained is None else cfg.q0_chained[0].tolist(),
            "t_final": cfg.options.t_final, "dt": cfg.options.dt, "options": to_plain(cfg.options),
            "overrides": changed, "lag_tau": None if ctx.lag_tau is None else dict(ctx.lag_tau),
            "smooth_law": ctx.smooth, "ideal_fine": "continuous" if ctx.smooth else f"sampled at dt/{FINE_FACTOR}",
            "runs": {"ideal": ctx.runs[REFERENCE].record(), "physics": ctx.runs[PHYSICS].record()}}
