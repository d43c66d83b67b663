"""RunConfig: one frozen, typed, validated description of a run (or of a batch of runs from N initial
states), built once from CLI flags, a study row, Python keywords or a recorded run.json.

    from nh_mujoco.runs import RunConfig, simulate
    cfg = RunConfig.build("car", "sstsmc", q0_chained=[0.3, 0.4, 0.2, 0.5], backend="mujoco",
                          settings={"k_return": 1.0, "speed": 1.5, "latency": 2, "noise.theta": 0.002},
                          t_final=10)
    run = simulate(cfg)                       # nh_mujoco.runs.Run
    cfg.run_id(), cfg.settings()["speed"]     # '3f0c…', 1.5
    again = RunConfig.from_record(run.record()["config"]).replace(speed=1.0)

It composes the option objects each layer owns (the law's ``Gains``, the kinematic model's
parameters, :class:`~nh_mujoco.ideal.SimOptions` and, for MuJoCo, :class:`~nh_mujoco.physics.runner.PhysicsOptions`
with its :class:`~nh_mujoco.servo.ServoLimits`, MJCF parameters, noise and seed); those layers keep
taking their own objects and never import this module.  Every ``name = value`` is a run key of
:mod:`nh_mujoco.runs.keys`; values are coerced to the key's type (strings from ``--set`` too) and
checked with the owning layer's messages.

The **run-id** of a run is the first 16 hex digits of the SHA-256 of the canonical JSON (sorted keys,
no spaces, floats as shortest round-trip repr) of its resolved config: every key with its value,
package defaults included, so that a run-id names a result whatever spelled the run; the keys that
choose how a run executes (``engine``, ``threads``) and what it records (``record_states``,
``with_reference``) are left out, since they do not change the result.  Run-ids hash the config, not
the code: rows and run.json files record the versions.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers import loading
from nh_mujoco.controllers.base import Controller
from nh_mujoco.controllers.goal import in_goal_frame
from nh_mujoco.ideal import SimOptions
from nh_mujoco.ideal.sim import check_q0
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.base import coerce_like, make_params
from nh_mujoco.kinematics.chained import get_chained
from nh_mujoco.runs.keys import (
    EXECUTION_KEYS,
    NOISE_PREFIX,
    PHYSICS_SCALARS,
    TRUE_PREFIX,
    RunKey,
    key_name,
    run_keys,
)

BACKENDS = ("kinematic", "mujoco")
LONG_RUN_PERIODS = 1_000_000
"""A run of more control periods (``t_final / dt``) is refused unless the caller allows it
(``allow_long=True``, ``--allow-long``): at the MuJoCo backend's few thousand periods per second, 10^6
periods take several minutes (the hard cap of the simulators is 10^7)."""
MAX_SOLREF_SOFTNESS = 0.1
"""Largest ``solref`` timeconst x dampratio [s]: MuJoCo's contact stiffness goes as 1 / (timeconst *
dampratio)^2, so a softer contact lets the vehicle sink into the floor under its weight (the car's
free joint, 0.150 m above the floor with the models' (0.005, 1), after 2 s of ``mj_step`` from rest:
0.146 m at (0.1, 1), 0.060 m at (0.5, 1); at (1e9, 1e9) it falls through the floor) -- physics that is
no longer physical, refused up front."""

def canonical_json(obj: Any) -> str:
    """Sorted keys, no whitespace, floats as shortest round-trip repr; NaN/inf refused."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def hash_id(obj: Any) -> str:
    """First 16 hex digits of the SHA-256 of ``canonical_json(obj)``."""
    return hashlib.sha256(canonical_json(obj).encode()).hexdigest()[:16]


def to_plain(obj: Any) -> Any:
    """A dataclass (nested, with mapping fields) or tuple as plain dicts and lists, for JSON."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): to_plain(v) for k, v in obj.items()}
    if isinstance(obj, (tuple, list)):
        return [to_plain(v) for v in obj]
    return obj


@dataclasses.dataclass(frozen=True)
class Recording:
    """What a run records besides its trajectory (never changes the result).

    ``record_states``: record the full MuJoCo state at this rate [Hz] or faster (``states.npz``, what
    ``nh-mujoco render`` replays); ``with_reference``: also run the ideal kinematic loop of the same
    law, gains and q0 (the ghost of a video)."""

    record_states: float | None = None
    with_reference: bool = False


@dataclasses.dataclass(frozen=True, eq=False)
class RunConfig:
    """One run (or a batch of runs that differ only in their initial state), resolved and validated.

    Build it with :meth:`build` (or :meth:`from_record`), never field by field: the constructor does
    not validate.  ``q0`` holds the physical initial states ``(N, n)``; ``q0_chained`` the chained
    coordinates they were given in, or None; ``batch`` whether a batch ``(N, n)`` was given.
    """

    vehicle: str
    controller: str
    backend: str
    gains: Any
    model_params: Any
    options: SimOptions
    q0: np.ndarray
    q0_chained: np.ndarray | None
    batch: bool
    physics: Any = None                 # PhysicsOptions for backend "mujoco"
    recording: Recording = Recording()
    goal: tuple[float, float, float] | None = None   # the goal pose; None: the model's goal (the origin)

    # --- construction -------------------------------------------------------------------------

    @classmethod
    def build(cls, vehicle: str | None, controller: str | type | Controller, *, q0: Any = None, q0_chained: Any = None,
              backend: str = "kinematic", settings: Mapping[str, Any] | None = None,
              gains: Mapping[str, Any] | None = None, model_params: Mapping[str, Any] | None = None,
              friction: Any = None, noise_std: Mapping[str, Any] | None = None,
              record_states: float | None = None, with_reference: bool = False, robot: Any = None,
              robot_base_dir: Any = None, **options: Any) -> RunConfig:
        """Validate and resolve a run.

        ``settings``: run keys (``nh-mujoco list`` prints them; values may be strings, as ``--set``
        gives them); ``gains`` / ``model_params`` / ``friction`` / ``noise_std`` give parts of them by
        their part; further keyword arguments are :class:`~nh_mujoco.ideal.SimOptions` fields.
        ``robot``: a robot binding (a TOML path, relative to ``robot_base_dir``, default the current
        directory, or a loaded :class:`~nh_mujoco.physics.robots.Robot`; docs/robots.md) to run on
        instead of the shipped model (backend ``mujoco``); ``vehicle`` may then be None, and must
        otherwise be the binding's.  Bad input raises a typed error (:mod:`nh_mujoco.errors`) naming
        the value and what is allowed."""
        bound = None
        if robot is not None:
            bound = _robot(robot, robot_base_dir, vehicle, backend)
            vehicle = bound.vehicle
        elif vehicle is None:
            try:
                get_model(vehicle)   # type: ignore[arg-type]   # refused, naming the vehicles
            except errors.UnknownNameError as exc:
                raise errors.UnknownNameError(f"{exc} (or a robot binding, docs/robots.md)") from None
        assert vehicle is not None, "get_model(None) raises"
        get_model(vehicle)
        if not isinstance(controller, (str, type, Controller)):
            from nh_mujoco.controllers import REGISTRY
            raise errors.unknown_name("controller (a name, PATH.py:Class, package.module:Class, a class or a "
                                      "Controller object)", str(controller),
                                      (k for k in REGISTRY if not k.startswith("_")))
        controller = loading.pin(controller)      # a file or module law: its path and hash (loading)
        law = loading.law_class(controller, vehicle)
        instance = loading.instance_of(controller)   # a Controller object: its own gains and lengths
        for what, given in (("settings (overrides)", settings), ("gains", gains), ("model_params", model_params),
                            ("noise_std", noise_std)):
            if given is not None and not isinstance(given, Mapping):
                raise errors.BadParameterError(f"{what} must be a mapping of run key to value, e.g. "
                                               f"{{'gamma': 1.5}}; got {given!r}")
        _check_recording(record_states)
        if backend not in BACKENDS:
            raise errors.unknown_name("backend", backend, BACKENDS)
        mujoco = backend == "mujoco"
        if not mujoco and (friction is not None or noise_std):
            raise errors.BadParameterError("friction and noise need --backend mujoco (the kinematic model has neither)")
        if not mujoco and (record_states is not None or with_reference):
            raise errors.BadParameterError("record_states and with_reference need backend 'mujoco' (an ideal run's "
                                           "trajectory is its whole state)")
        keys = run_keys(vehicle, controller, backend)
        merged = dict(settings or {})
        for name in options:
            if name in keys and keys[name].part != "options":
                raise errors.UnknownNameError(f"{name!r} is not a simulation option but a run key ({keys[name].part}): "
                                              f"give it as overrides={{{name!r}: ...}} (settings)")
        SimOptions.from_kwargs(**options)        # unknown option names: today's message
        by_part = {"gains": gains or {}, "model": model_params or {}, "noise": noise_std or {}, "options": options,
                   "physics": {} if friction is None else {"friction": friction}}
        what = f"parameter of {loading.display(controller)} on {vehicle}"
        for part, values in by_part.items():
            for field, value in values.items():
                name = key_name(keys, part, field, what=what)
                if name in merged:
                    raise errors.BadParameterError(f"run key {name!r} is given twice (as a setting and as an "
                                                   f"argument)")
                merged[name] = value
        parts = _split(keys, merged, what, vehicle)
        if instance is not None:
            parts["gains"] = {**to_plain(instance.gains), **parts["gains"]}
            parts["model"] = {**to_plain(instance.model_params), **parts["model"]}
        elif bound is not None:     # the law's lengths default to the robot's, as measured (docs/robots.md)
            parts["model"] = {**bound.lengths(), **parts["model"]}
        gains_obj = make_params(law.Gains, parts["gains"],
                                owner=f"controller {loading.display(controller)} on {vehicle}")
        params = get_model(vehicle).params(**parts["model"])
        if instance is not None:
            _check_instance(instance, controller, gains_obj, params)
        opt = _sim_options(parts["options"])
        q0_arr, xc, batch = _initial_states(vehicle, params, q0, q0_chained)
        physics = physics_options(vehicle, parts, params) if mujoco else None
        if physics is not None and bound is not None:
            physics = dataclasses.replace(physics, robot=bound)
        if physics is not None:
            from nh_mujoco.physics.runner import steps_per_period
            steps_per_period(opt.dt, physics.timestep)
            _check_physics_bounds(physics, opt)
        if instance is None:
            law(gains=gains_obj, model_params=params)  # a law refuses its gains here (e.g. not Hurwitz)
        goal = None
        if "goal" in parts["goal"]:
            goal = get_model(vehicle).check_goal_pose(_floats(parts["goal"]["goal"], "goal"))
            goal = None if goal == (0.0, 0.0, 0.0) else goal
        return cls(vehicle, controller, backend, gains_obj, params, opt, q0_arr, xc, batch, physics,
                   Recording(record_states, bool(with_reference)), goal)

    @classmethod
    def from_record(cls, record: Mapping[str, Any], **recording: Any) -> RunConfig:
        """The config of a recorded run: the ``config`` of run.json (formats 1 and 2), of a
        comparison's runs, or a sweep row's ``resolved_json``."""
        if record.get("replayable") is False:
            raise errors.BadParameterError(f"this run cannot be replayed: {record.get('not_replayable', '')}")
        try:
            vehicle, controller = record["vehicle"], record["controller"]
            backend = record.get("backend", "kinematic")
            settings = _record_settings(record, run_keys(vehicle, controller, backend), backend)
            rec = record.get("recording") or {}
            kw = {"record_states": rec.get("record_states"), "with_reference": rec.get("with_reference", False)}
            kw.update(recording)
            if record.get("robot"):     # the binding, pinned to the model it ran (refused if it changed)
                kw["robot"] = f"{record['robot']['binding']}#model_sha256={record['robot']['model_sha256']}"
            if record.get("q0_chained") is not None:
                return cls.build(vehicle, controller, q0_chained=record["q0_chained"], backend=backend,
                                 settings=settings, **kw)
            return cls.build(vehicle, controller, q0=record["q0"], backend=backend, settings=settings, **kw)
        except (KeyError, TypeError, AttributeError) as exc:
            raise errors.BadParameterError(f"not a run config record: missing or malformed {exc}") from None

    def replace(self, **settings: Any) -> RunConfig:
        """This config with some run keys changed (validated as :meth:`build`)."""
        return self._rebuild({**self.settings(), **settings})

    def with_initial(self, *, q0: Any = None, q0_chained: Any = None) -> RunConfig:
        """This config from other initial states (one or a batch), checked as :meth:`build` checks
        them; the run keys are not validated again (they are this config's)."""
        q0_arr, xc, batch = _initial_states(self.vehicle, self.model_params, q0, q0_chained)
        return dataclasses.replace(self, q0=q0_arr, q0_chained=xc, batch=batch)

    def with_recording(self, record_states: float | None = None, with_reference: bool = False) -> RunConfig:
        return dataclasses.replace(self, recording=Recording(record_states, with_reference))

    def _rebuild(self, settings: Mapping[str, Any]) -> RunConfig:
        rec: dict[str, Any] = dataclasses.asdict(self.recording)
        if self.robot is not None:
            rec["robot"] = self.robot
        if self.q0_chained is not None:
            xc = self.q0_chained if self.batch else self.q0_chained[0]
            return RunConfig.build(self.vehicle, self.controller, q0_chained=xc, backend=self.backend,
                                   settings=settings, **rec)
        return RunConfig.build(self.vehicle, self.controller, q0=self.q0 if self.batch else self.q0[0],
                               backend=self.backend, settings=settings, **rec)

    # --- views ----------------------------------------------------------------------------------

    @property
    def robot(self) -> Any:
        """The robot binding (:class:`~nh_mujoco.physics.robots.Robot`) the run drives, or None."""
        return None if self.physics is None else self.physics.robot

    @property
    def replayable(self) -> bool:
        """False for a run of a Controller object (its record cannot rebuild the law: ``not_replayable``)."""
        return loading.parse(self.controller).kind != "instance"

    @property
    def n_runs(self) -> int:
        return len(self.q0)

    @property
    def law(self) -> type[Controller]:
        return loading.law_class(self.controller, self.vehicle)

    def make_controller(self, gains: Any = None, *, to_goal: bool = True) -> Controller:
        """A fresh instance of the configured law (``gains``: other gains of it, e.g. a row's in a
        grouped batch); a law from outside the package checked on every call
        (:func:`nh_mujoco.controllers.loading.checked`); run to the goal pose unless ``to_goal`` is False."""
        instance = loading.instance_of(self.controller)
        if instance is not None:        # a copy of the object (its own gains), so that runs never share state
            _check_instance(instance, self.controller, self.gains if gains is None else gains, self.model_params)
            ctrl = loading.checked(copy.deepcopy(instance))
        else:
            ctrl = self.law(gains=self.gains if gains is None else gains, model_params=self.model_params)
            ctrl = ctrl if loading.is_shipped(self.controller) else loading.checked(ctrl)
        return ctrl if self.goal is None or not to_goal else in_goal_frame(ctrl, self.goal)

    def keys(self) -> dict[str, RunKey]:
        return run_keys(self.vehicle, self.controller, self.backend)

    def settings(self) -> dict[str, Any]:
        """Every run key of this run with its resolved value (JSON types; MJCF parameters the run
        does not set are left out: they keep the model file's value)."""
        values: dict[str, Mapping[str, Any]] = {"gains": to_plain(self.gains), "model": to_plain(self.model_params),
                                                "options": to_plain(self.options),
                                                "goal": {"goal": list(self.goal or (0.0, 0.0, 0.0))}}
        phy = self.physics
        if phy is not None:
            values.update({"physics": {k: to_plain(getattr(phy, k)) for k in PHYSICS_SCALARS},
                           "servo": to_plain(phy.servo), "mjcf": to_plain(phy.model_overrides),
                           "noise": {s: float(phy.noise_std.get(s, 0.0)) for s in get_model(self.vehicle).state_names},
                           "true_model": {**to_plain(self.model_params), **phy.true_lengths}})
        return {name: values[key.part][key.field] for name, key in self.keys().items()
                if key.part in values and key.field in values[key.part]}

    def row(self, i: int) -> RunConfig:
        """The single run ``i`` of a batch."""
        xc = None if self.q0_chained is None else self.q0_chained[i:i + 1]
        return dataclasses.replace(self, q0=self.q0[i:i + 1], q0_chained=xc, batch=False)

    def record(self, i: int | None = None) -> dict[str, Any]:
        """The run.json ``config`` (of run ``i`` of a batch; ``None``: all initial states)."""
        model = get_model(self.vehicle)
        if i is None:
            q0: Any = self.q0.tolist() if self.batch else self.q0[0].tolist()
            xc: Any = None if self.q0_chained is None else (
                self.q0_chained.tolist() if self.batch else self.q0_chained[0].tolist())
        else:
            q0 = self.q0[i].tolist()
            xc = None if self.q0_chained is None else self.q0_chained[i].tolist()
        physics = None if self.physics is None else to_plain(self.physics)
        if physics is not None:
            physics.pop("robot")         # recorded on its own, below (and absent for the shipped models)
        extra: dict[str, Any] = {} if self.robot is None else {"robot": self.robot.record()}
        if not self.replayable:
            extra.update(replayable=False,
                         not_replayable=loading.NOT_REPLAYABLE.format(cls=loading.parse(self.controller).cls))
        return {**extra, "vehicle": self.vehicle, "controller": self.controller, "controller_title": self.law.title,
                "backend": self.backend, "gains": to_plain(self.gains), "model_params": to_plain(self.model_params),
                "q0": q0, "q0_chained": xc, "options": to_plain(self.options), "physics": physics,
                "seed": None if self.physics is None else self.physics.seed,
                "state_names": list(model.state_names), "input_names": list(model.input_names),
                "recording": to_plain(self.recording), "goal": None if self.goal is None else list(self.goal)}

    def identity(self, i: int = 0) -> dict[str, Any]:
        """What the run-id of run ``i`` hashes: the resolved config without what never changes results."""
        rec = self.record(i)
        for key in ("controller_title", "state_names", "input_names", "seed", "recording"):
            rec.pop(key)
        if rec["goal"] is None:      # the origin: the run-id of the run as before goal poses existed
            rec.pop("goal")
        rec["controller"] = loading.parse(self.controller).identity()   # a file law by its content, not its path
        if "robot" in rec:               # a robot by its compiled model, not its path
            rec["robot"] = {"model_sha256": rec["robot"]["model_sha256"]}
        if rec["physics"] is not None:
            for key in EXECUTION_KEYS:
                rec["physics"].pop(key)
            if rec["physics"]["friction"] is None:        # the model's own: the same run as friction = 1
                rec["physics"]["friction"] = self.keys()["friction"].default
        return rec

    def run_id(self, i: int = 0) -> str:
        """Run-id of run ``i`` (module docstring)."""
        return hash_id(self.identity(i))

    def structure_key(self) -> str:
        """Configs with equal keys can run as rows of one batch (:func:`nh_mujoco.runs.simulate_many`):
        the canonical JSON of everything but what a row may have of its own: the initial states, and for
        MuJoCo the per-run fields of :data:`nh_mujoco.physics.runner.ROW_FIELDS` (friction, MJCF and
        payload parameters, true lengths, seed, noise, the servo's numeric limits, latency) and, for the
        sampled loops, the law's gains.  It keeps the vehicle, law, model parameters, backend,
        SimOptions, timestep, integrator, the servo's code-path settings, settle time, and how the batch
        executes and records (engine, threads, recording)."""
        rec = self.record(0)
        for key in ("q0", "q0_chained", "seed", "controller_title", "state_names", "input_names"):
            rec.pop(key)
        if self.options.mode != "continuous":      # a sampled batch runs each row's gains (controllers.grouped)
            rec.pop("gains")
        if rec["physics"] is not None:
            from nh_mujoco.physics.runner import ROW_FIELDS
            from nh_mujoco.servo.limits import NUMERIC_LIMITS
            servo = {k: v for k, v in rec["physics"]["servo"].items() if k not in NUMERIC_LIMITS}
            for key in ROW_FIELDS:
                rec["physics"].pop(key)
            rec["physics"]["servo"] = servo      # its code-path settings stay shared
        return canonical_json(rec)


# --- helpers of build ---------------------------------------------------------------------------------


def _check_instance(instance: Controller, spec: str, gains: Any, params: Any) -> None:
    """BadParameterError unless ``gains`` and ``params`` are the Controller object's own (an object
    brings them: a run of it cannot set others)."""
    for what, given, own in (("gains", gains, instance.gains), ("model parameters", params, instance.model_params)):
        if given != own:
            raise errors.BadParameterError(
                f"controller {loading.display(spec)}: a Controller object runs with its own {what} ({own}); "
                f"build another object, or give its class, to run with {given}")


def _robot(robot: Any, base_dir: Any, vehicle: str | None, backend: str) -> Any:
    """The loaded binding of ``robot`` (a path or a Robot), checked against ``vehicle`` and ``backend``."""
    from nh_mujoco.physics.robots import Robot, load_robot
    bound = robot if isinstance(robot, Robot) else load_robot(robot, base_dir)
    if vehicle is not None and vehicle != bound.vehicle:
        raise errors.BadParameterError(f"vehicle {vehicle!r} disagrees with the robot binding {bound.binding}, "
                                       f"which binds {bound.vehicle!r} (give no vehicle, or that one)")
    if backend != "mujoco":
        raise errors.BadParameterError(f"a robot binding ({bound.binding}) runs in MuJoCo: needs backend 'mujoco'")
    return bound


def _split(keys: Mapping[str, RunKey], settings: Mapping[str, Any], what: str,
           vehicle: str) -> dict[str, dict[str, Any]]:
    parts: dict[str, dict[str, Any]] = {p: {} for p in ("options", "gains", "model", "physics", "noise", "servo",
                                                           "mjcf", "true_model", "goal")}
    for name, value in settings.items():
        if name not in keys:
            raise errors.unknown_name(what, name, keys)
        key = keys[name]
        if isinstance(value, bool) and key.type in ("int", "float"):
            raise errors.BadParameterError(f"parameter {name!r} must be a number, got {value!r}")
        if key.part == "mjcf" and key.type in MJCF_COUNTS:
            count = MJCF_COUNTS[key.type]
            items = _mjcf_value(vehicle, name, value)
            if np.ndim(items) != 1 or len(items) != count:
                raise errors.BadParameterError(f"parameter {name!r} takes {count} numbers ({key.type}), got "
                                               f"{value!r}")
            if name == "solref" and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in items) \
                    and items[0] > 0 and items[1] > 0 and items[0] * items[1] > MAX_SOLREF_SOFTNESS:
                raise errors.BadParameterError(
                    f"parameter 'solref' ({items[0]:g}, {items[1]:g}) is softer than the bound timeconst x dampratio "
                    f"<= {MAX_SOLREF_SOFTNESS:g} s: the vehicle would sink into the floor under its weight "
                    f"(the models use 0.005, 1)")
        if key.part == "true_model":
            length = coerce_like(1.0, value, name=name, owner="physics")
            if not (np.isfinite(length) and length > 0):
                raise errors.BadParameterError(f"parameter {name!r} (a true length) must be a finite number > 0 "
                                               f"[m], got {length!r}")
        parts[key.part][key.field] = value
    return parts


def periods(options: SimOptions) -> int:
    """Control periods of a run of these options (``t_final / dt``, rounded)."""
    return int(round(options.t_final / options.dt))


def check_length(config: RunConfig, allow_long: bool = False) -> None:
    """BadParameterError (one line) for a run of more than :data:`LONG_RUN_PERIODS` control periods,
    unless ``allow_long``."""
    n = periods(config.options)
    if n > LONG_RUN_PERIODS and not allow_long:
        o = config.options
        raise errors.BadParameterError(
            f"t_final / dt = {o.t_final:g} / {o.dt:g} = {n:.3g} control periods, more than the limit of "
            f"{LONG_RUN_PERIODS:.0e} per run (minutes to hours of computing): pass --allow-long "
            f"(allow_long=True) to run it, or shorten t_final")


def _check_recording(record_states: Any) -> None:
    if record_states is None:
        return
    if isinstance(record_states, bool) or not isinstance(record_states, (int, float)) or \
            not (np.isfinite(record_states) and record_states > 0):
        raise errors.BadParameterError(f"record_states must be a rate in Hz, a finite number > 0 (or None), "
                                       f"got {record_states!r}")


def _check_physics_bounds(phy: Any, opt: SimOptions) -> None:
    """Bounds of the physics options that depend on the run (``PhysicsOptions.validate`` checks the
    others): the latency within the horizon."""
    from nh_mujoco.physics.runner import check_latency
    check_latency(phy.latency, periods(opt), opt)


def _floats(value: Any, name: str) -> Any:
    """A list of numbers given as ``"a,b,c"`` (``--set``) as a list; anything else as it is."""
    if isinstance(value, str):
        try:
            return [float(v) for v in value.split(",")]
        except ValueError:
            raise errors.BadParameterError(f"parameter {name!r} must be numbers separated by commas, "
                                           f"got {value!r}") from None
    return value


def _sim_options(values: Mapping[str, Any]) -> SimOptions:
    base = SimOptions()
    opt = dataclasses.replace(base, **{k: coerce_like(getattr(base, k), v, name=k, owner="simulation options")
                                       for k, v in values.items()})
    opt.validate()
    return opt


def _initial_states(vehicle: str, params: Any, q0: Any, q0_chained: Any) -> tuple[np.ndarray, np.ndarray | None, bool]:
    if (q0 is None) == (q0_chained is None):
        raise errors.BadParameterError("give exactly one of q0 and q0_chained")
    model = get_model(vehicle)
    for name, given in (("q0", q0), ("q0_chained", q0_chained)):
        if given is not None:
            _check_not_bools(name, given)
            try:
                shape = np.shape(given)
            except ValueError:      # ragged lists
                raise errors.BadShapeError(f"{name} must be one state or a list of states of equal length, got "
                                           f"{given!r}") from None
            if len(shape) == 2 and shape[0] == 0:
                raise errors.BadShapeError(f"{name} must hold at least one initial state, got shape "
                                           f"{np.shape(given)}")
    if q0_chained is None:
        return check_q0(model, q0), None, np.ndim(q0) == 2
    cf = get_chained(vehicle)
    try:
        xc = np.atleast_2d(np.asarray(q0_chained, dtype=float))
    except (TypeError, ValueError):
        raise errors.BadParameterError(f"q0_chained must be numbers, got {q0_chained!r}") from None
    if xc.ndim != 2 or xc.shape[1] != cf.n:
        raise errors.BadShapeError(f"q0_chained for {vehicle} must have {cf.n} values "
                                   f"(x1..x{cf.n}), got shape {np.shape(q0_chained)}")
    if not np.all(np.isfinite(xc)):
        raise errors.NonFiniteError(f"q0_chained must be finite, got {xc.tolist()}")
    return check_q0(model, cf.from_chained(xc, params)), xc, np.ndim(q0_chained) == 2


def _check_not_bools(name: str, given: Any) -> None:
    """Booleans are not coordinates (numpy would take True for 1.0)."""
    if isinstance(given, (bool, np.bool_)) or (isinstance(given, np.ndarray) and given.dtype == bool):
        raise errors.BadParameterError(f"{name} must be numbers, got {given!r}")
    if isinstance(given, (list, tuple)):
        for item in given:
            if isinstance(item, (bool, np.bool_)):
                raise errors.BadParameterError(f"{name} must be numbers, got {list(given)!r}")
            if isinstance(item, (list, tuple, np.ndarray)):
                _check_not_bools(name, item)


MJCF_COUNTS = {"pair of floats": 2, "3 floats": 3}
"""Values an MJCF run key of each type takes."""


def _mjcf_value(vehicle: str, name: str, value: Any) -> Any:
    """An MJCF parameter: a number or a list (``solref=0.02,1``); load_spec checks the ranges."""
    if not isinstance(value, str):
        return list(value) if isinstance(value, tuple) else value
    try:
        items = [float(x) for x in value.split(",")]
    except ValueError:
        raise errors.BadParameterError(
            f"parameter {name!r} of the {vehicle} model must be a number or comma-separated numbers, "
            f"got {value!r}") from None
    return items[0] if len(items) == 1 else items


def physics_options(vehicle: str, parts: Mapping[str, Mapping[str, Any]], params: Any) -> Any:
    """:class:`~nh_mujoco.physics.runner.PhysicsOptions` from the MuJoCo parts of a run's keys
    (``physics``, ``servo``, ``mjcf``, ``noise``, ``true_model``), coerced and validated."""
    from nh_mujoco.physics.runner import PhysicsOptions
    from nh_mujoco.servo import ServoLimits
    base = PhysicsOptions()
    servo = make_params(ServoLimits, parts["servo"], owner="servo layer")
    scalars = dict(parts["physics"])
    friction = scalars.pop("friction", None)
    if friction is not None:
        friction = coerce_like(1.0, friction, name="friction", owner="physics")
    scalars = {k: coerce_like(getattr(base, k), v, name=k, owner="physics") for k, v in scalars.items()}
    # canonical: no zero-noise entries, no true length equal to the law's (each the same run as without)
    noise = {k: coerce_like(0.0, v, name=NOISE_PREFIX + k, owner="physics") for k, v in parts["noise"].items()}
    noise = {k: v for k, v in noise.items() if v != 0.0}
    true_lengths = {k: coerce_like(1.0, v, name=TRUE_PREFIX + k, owner="physics")
                    for k, v in parts["true_model"].items()}
    true_lengths = {k: v for k, v in true_lengths.items() if v != getattr(params, k)}
    mjcf = {k: _mjcf_value(vehicle, k, v) for k, v in parts["mjcf"].items()}
    phy = dataclasses.replace(base, servo=servo, model_overrides=mjcf, friction=friction, noise_std=noise,
                              true_lengths=true_lengths, **scalars)
    phy.validate(get_model(vehicle).state_names)
    return phy


def _record_settings(record: Mapping[str, Any], keys: Mapping[str, RunKey], backend: str) -> dict[str, Any]:
    """Run keys of a recorded config (run.json formats 1 and 2)."""
    values: dict[str, Mapping[str, Any]] = {"gains": record.get("gains", {}), "model": record.get("model_params", {}),
                                            "options": record.get("options", {}),
                                            "goal": {} if record.get("goal") is None else {"goal": record["goal"]}}
    phy = record.get("physics")
    if backend == "mujoco" and phy:
        values.update({"physics": {k: phy[k] for k in PHYSICS_SCALARS if k in phy and phy[k] is not None},
                       "servo": phy.get("servo", {}), "mjcf": phy.get("model_overrides", {}),
                       "noise": phy.get("noise_std", {}), "true_model": phy.get("true_lengths", {})})
    return {name: values[key.part][key.field] for name, key in keys.items()
            if key.part in values and key.field in values[key.part]}
