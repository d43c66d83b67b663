"""Closed loop of a kinematic controller on MuJoCo dynamics, through the servo layer.

    from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
    res = simulate_physics(ctrl, q0, options=SimOptions(t_final=20, dt=0.01), physics=PhysicsOptions())

Every control period ``dt`` (``SimOptions.dt``, an integer multiple ``k`` of the physics timestep):

1. the measured state (``nh_mujoco.physics.state.VehicleState``, read by name from qpos) is delayed by
   ``latency`` periods and corrupted by seeded Gaussian noise, and the controller steps on it;
2. the servo layer (``nh_mujoco.servo``) turns the kinematic command into actuator controls, applying
   and counting every limit;
3. MuJoCo advances ``k`` steps (``mj_step(m, d, nstep=k)`` for one run; ``mujoco.batch.Batch.step``
   (C threads, bit-identical to the loop) for a batch);
4. MuJoCo's warning counters (all ``mjtWarning``), the state and the contacts are checked: MuJoCo
   silently resets a diverged simulation, so a warning, a non-finite or huge value, a tipped-over
   chassis or non-physical contact (the chassis or trailer body on the floor, a wheel sunk deeper than
   :data:`PENETRATION_LIMIT`) stops the run as ``diverged`` with the reason; the rows after a stop
   repeat the last valid state;
5. the singular sets are checked on the true measured state exactly as in the ideal simulator.

The result is the ideal simulator's :class:`~nh_mujoco.ideal.sim.BatchResult`, assembled by the same
:func:`~nh_mujoco.ideal.sim.assemble_result`, so verdicts and metrics mean the same in both. Rows:
the true measured state and the commanded (pre-limit) inputs; ``extra`` columns: ``<input>_applied``
(post-limit), ``<angle>_command`` (the servo's steering command state), ``sat_<limit>`` (1 where the
limit acted in that period), ``slip_<wheel>`` (contact-point slip speed, sampled at the last physics
step of each period) and ``normal_force_max`` (largest single-wheel normal force, same sampling);
``extra_metrics``: ``saturation_count`` / ``saturation_fraction`` {limit: value}, ``max_slip_speed``
and ``rms_slip_speed`` {wheel: m/s}, ``max_normal_force_over_weight`` and ``physics_steps``.
"""

from __future__ import annotations

import abc
import collections
import copy
import dataclasses
import math
import struct
import threading
from typing import Any, Hashable, Mapping, Sequence

import mujoco
import mujoco.batch
import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers.base import Controller
from nh_mujoco.ideal.ledger import RunLedger
from nh_mujoco.ideal.sim import BatchResult, SimOptions, assemble_result, check_not_singular, check_q0, singular_sets_of
from nh_mujoco.physics.kernels import FAULTS, after_period, fault_codes
from nh_mujoco.physics.models import LAYOUTS, load_spec, parameter_names
from nh_mujoco.physics.record import StateRecorder
from nh_mujoco.physics.robots import Robot, robot_spec, wrap_servo
from nh_mujoco.physics.state import VehicleState, WheelContacts, add_contact_sensors, servo_plant, vehicle_weight
from nh_mujoco.progress import PERIOD_BLOCK, PeriodCallback
from nh_mujoco.servo import Servo, ServoLimits, ServoPlant, make_servo

INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "rk4": mujoco.mjtIntegrator.mjINT_RK4,
               "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}
ENGINES = ("auto", "batch", "loop")
WARNINGS = tuple(name for name in mujoco.mjtWarning.__members__ if name != "mjNWARNING")
SETTLE_TOL = 5e-3
"""Largest change of a state [m, rad] while the initial state settles (the servos hold it to ~2e-4)."""
TIP_LIMIT_DEG = 60.0
"""A chassis tilted further than this from level has tipped over: the run stops as ``diverged``."""
PENETRATION_LIMIT = 0.01
"""A wheel deeper in the floor than this [m] is non-physical contact: the run stops as ``diverged``.
Measured (docs/mujoco_modelling.md): 0.02-0.03 mm at the models' solref (0.005, 1) in every vehicle's
10 s runs, 0.36 mm at (0.02, 1), 4.6 mm at (0.1, 1), the softest contact the run keys allow."""

MAX_LATENCY = 10_000
"""Largest ``latency`` [control periods] (and never more than the run's periods): the runner's delay
line holds latency + 1 states per run (10^4 periods is 100 s at the default dt; the studies use <= 32)."""
MAX_SETTLE_TIME = 10.0
"""Longest ``settle_time`` [s] (the vehicles come to rest on the ground within the default 0.2 s)."""
MAX_SEED = 2**63 - 1
"""Largest noise ``seed`` (study rows store it as a 64-bit integer)."""


@dataclasses.dataclass(frozen=True)
class PhysicsOptions:
    """How the physics closed loop runs (the horizon, dt and verdict tolerances are ``SimOptions``).

    Attributes:
      timestep: MuJoCo timestep [s] (the models' 0.002); ``SimOptions.dt`` must be an integer multiple,
        and it must not exceed half the contact time constant (solref), which MuJoCo would otherwise
        raise to 2 * timestep without a word.
      integrator: ``implicitfast`` (default, as the models), ``implicit``, ``rk4`` or ``euler``.
      friction: ground friction mu (floor), None = the model's 1.0.
      model_overrides: further ``load_spec`` parameters (``wheel_kv``, ``solref``, ...; see
        ``nh_mujoco.physics.parameter_names``). Lengths come from the controller's model parameters.
      true_lengths: {model parameter: length [m]} of the MJCF vehicle where it differs from what the
        controller believes (a model-parameter error: e.g. ``{"l": 1.1}`` runs a law designed for
        l = 1 on a car of wheelbase 1.1). The measured state and the servo layer (Ackermann angles,
        electronic differential) use the true MJCF geometry; the controller keeps its own.
      servo: limits and settings of the servo layer.
      latency: delay of the measured state fed to the controller and the servo, in control periods
        (>= 0; before t = latency * dt they see the initial state).
      noise_std: {state name: standard deviation} of zero-mean Gaussian noise added to the measured
        state the controller and servo see (the recorded trajectory is the truth).
      seed: seed of the noise: a run draws its noise from ``numpy.random.default_rng([seed, 0])``,
        alone or as any row of a batch (where each row has its own seed, see ``simulate_physics(rows=...)``),
        so a row of a batch is the same run alone, however the runs were batched; the runs of one batch
        with the same seed see the same noise sequence.
      settle_time: time [s] the initial state settles on the ground with the wheels held before t = 0.
      engine: ``auto`` (one MjData for N = 1, ``mujoco.batch.Batch`` for N > 1), ``batch`` or ``loop``
        (one MjData per run, stepped by ``mj_step(m, d, nstep=k)``).
      threads: threads of ``mujoco.batch.Batch`` (0: all CPUs; results do not depend on it).
      robot: a user's robot (:class:`~nh_mujoco.physics.robots.Robot`, from ``load_robot``) instead of
        the shipped model of the vehicle; None: the shipped model.
    """

    timestep: float = 0.002
    integrator: str = "implicitfast"
    friction: float | None = None
    model_overrides: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    true_lengths: Mapping[str, float] = dataclasses.field(default_factory=dict)
    servo: ServoLimits = dataclasses.field(default_factory=ServoLimits)
    latency: int = 0
    noise_std: Mapping[str, float] = dataclasses.field(default_factory=dict)
    seed: int = 0
    settle_time: float = 0.2
    engine: str = "auto"
    threads: int = 0
    robot: Any = None

    def validate(self, state_names: tuple[str, ...] = ()) -> None:
        if not (isinstance(self.timestep, (int, float)) and math.isfinite(self.timestep)):
            raise errors.NonFiniteError(f"physics timestep must be a finite number, got {self.timestep!r}")
        if not self.timestep > 0:
            raise errors.BadParameterError(f"physics timestep must be > 0, got {self.timestep!r}")
        if self.integrator not in INTEGRATORS:
            raise errors.unknown_name("integrator", self.integrator, INTEGRATORS)
        if self.friction is not None and not (math.isfinite(self.friction) and self.friction >= 0):
            raise errors.BadParameterError(f"friction must be a finite number >= 0, got {self.friction!r}")
        if "friction" in self.model_overrides:
            raise errors.BadParameterError(
                "give the ground friction as PhysicsOptions.friction, not in model_overrides")
        if not isinstance(self.servo, ServoLimits):
            raise errors.BadParameterError(f"servo must be a ServoLimits, got {self.servo!r}")
        self.servo.validate()
        if not (isinstance(self.latency, int) and not isinstance(self.latency, bool) and self.latency >= 0):
            raise errors.BadParameterError(
                f"latency must be an integer number of control periods >= 0, got {self.latency!r}")
        for name, std in self.noise_std.items():
            if state_names and name not in state_names:
                raise errors.unknown_name("state for noise_std", name, state_names)
            if not (isinstance(std, (int, float)) and math.isfinite(std) and std >= 0):
                raise errors.BadParameterError(f"noise_std[{name!r}] must be a finite number >= 0, got {std!r}")
        if not (isinstance(self.latency, int) and self.latency <= MAX_LATENCY):
            raise errors.BadParameterError(f"latency ({self.latency} control periods) must be at most {MAX_LATENCY} "
                                           f"(the delay line holds latency + 1 states per run)")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed <= MAX_SEED:
            raise errors.BadParameterError(f"seed must be an integer >= 0 and <= 2**63 - 1, got {self.seed!r}")
        if not (isinstance(self.settle_time, (int, float)) and math.isfinite(self.settle_time)
                and 0 <= self.settle_time <= MAX_SETTLE_TIME):
            got = f"{self.settle_time:g}" if isinstance(self.settle_time, float) else repr(self.settle_time)
            raise errors.BadParameterError(f"settle_time must be a finite number >= 0 and at most "
                                           f"{MAX_SETTLE_TIME:g} s (the vehicles are at rest within the default "
                                           f"0.2 s), got {got}")
        if self.engine not in ENGINES:
            raise errors.unknown_name("physics engine", self.engine, ENGINES)
        if isinstance(self.threads, bool) or not (isinstance(self.threads, int) and self.threads >= 0):
            raise errors.BadParameterError(f"threads must be an integer >= 0, got {self.threads!r}")
        if self.robot is not None and not isinstance(self.robot, Robot):
            raise errors.BadParameterError(f"robot must be a Robot (nh_mujoco.physics.robots.load_robot), "
                                           f"got {self.robot!r}")


ROW_FIELDS = ("friction", "model_overrides", "true_lengths", "noise_std", "seed", "servo", "latency")
"""The :class:`PhysicsOptions` fields that may differ between the runs of one batch
(``simulate_physics(rows=...)``): MuJoCo model *values* (ground friction, MJCF parameters, payload, the
true lengths of a model-parameter error: the state reader and the servo layer then use each run's own
geometry), the noise, the servo layer's numeric limits (:class:`~nh_mujoco.servo.limits.RowLimits`; its
code-path settings ``integrate_from`` and ``lag_compensation`` are shared) and the latency (each run
reads its own delay from one delay line); the model's structure and everything the loop shares stay
equal."""
EXECUTION_FIELDS = ("engine", "threads")
"""Fields that choose how a batch executes: the batch's (``physics``), whatever its rows say."""
SHARED_FIELDS = tuple(f.name for f in dataclasses.fields(PhysicsOptions)
                      if f.name not in ROW_FIELDS + EXECUTION_FIELDS)
"""The fields every row of a batch must share (timestep, integrator, settle_time): they set the loop's
period or the model's structure."""


def check_rows(physics: PhysicsOptions, rows: Any, n_runs: int) -> list[PhysicsOptions]:
    """The per-run options of a batch of ``n_runs`` runs: ``rows`` (one :class:`PhysicsOptions` per
    run), each equal to ``physics`` in :data:`SHARED_FIELDS`; ``None``: ``physics`` for every run.
    BadShapeError / BadParameterError name the row and the field."""
    if rows is None:
        return [physics] * n_runs
    rows = list(rows)
    if len(rows) != n_runs:
        raise errors.BadShapeError(f"rows must hold one PhysicsOptions per initial state ({n_runs}), got {len(rows)}")
    for i, row in enumerate(rows):
        if not isinstance(row, PhysicsOptions):
            raise errors.BadParameterError(f"rows[{i}] must be a PhysicsOptions, got {type(row).__name__}")
        for name in SHARED_FIELDS:
            if getattr(row, name) != getattr(physics, name):
                raise errors.BadParameterError(
                    f"rows[{i}].{name} = {getattr(row, name)!r} differs from the batch's {getattr(physics, name)!r}: "
                    f"the runs of one batch share {name}; only {', '.join(ROW_FIELDS)} may differ per run")
    return rows


def _model_key(physics: PhysicsOptions) -> str:
    """Equal for options that build the same MuJoCo model (friction and MJCF parameters; the shared
    fields are equal within a batch)."""
    return repr((physics.friction, sorted((k, v) for k, v in physics.model_overrides.items()),
                 sorted(physics.true_lengths.items())))


def check_latency(latency: int, n_periods: int, opt: SimOptions) -> None:
    """BadParameterError unless ``latency`` fits the run's ``n_periods`` control periods (a longer
    delay would only ever show the controller q0)."""
    if latency > n_periods:
        raise errors.BadParameterError(
            f"latency ({latency} control periods) must be at most the run's {n_periods} control periods "
            f"(t_final / dt = {opt.t_final:g} / {opt.dt:g}); a longer delay only ever shows the controller q0: "
            f"allowed: integers 0..{min(n_periods, MAX_LATENCY)}")


def steps_per_period(dt: float, timestep: float) -> int:
    """Physics steps per control period; BadParameterError unless ``dt`` is an integer multiple of ``timestep``."""
    ratio = dt / timestep
    k = int(round(ratio))
    if k < 1 or abs(ratio - k) > 1e-9 * max(1.0, ratio):
        raise errors.BadParameterError(f"dt ({dt:g}) must be an integer multiple of the physics timestep {timestep:g}")
    return k


MODEL_CACHE_SIZE = 8
"""How many compiled models :func:`build_model` keeps (least recently used dropped first): a model and
its spec hold about 7.5 MB (mostly the floor's texture), and compiling one costs ~15-20 ms."""


class _CompiledModel:
    """A compiled vehicle model and the spec it came from: hands out copies of the model (bit for bit
    equal, free to mutate), the spec's MJCF text and the servo plant (each computed once)."""

    def __init__(self, model: mujoco.MjModel, spec: mujoco.MjSpec):
        self._model, self._spec = model, spec
        self._xml: str | None = None
        self._plant: ServoPlant | None = None

    def model(self) -> mujoco.MjModel:
        """A new copy of the model."""
        return copy.copy(self._model)

    def xml(self) -> str:
        """The MJCF of the spec (``MjSpec.to_xml``)."""
        if self._xml is None:
            self._xml = self._spec.to_xml()
        return self._xml

    def plant(self) -> ServoPlant:
        """The model's :func:`~nh_mujoco.physics.state.servo_plant` (measured once; it is immutable)."""
        if self._plant is None:
            self._plant = servo_plant(self._model)
        return self._plant


_compiled: collections.OrderedDict[Hashable, _CompiledModel] = collections.OrderedDict()
_compiled_lock = threading.Lock()


def clear_model_cache() -> None:
    """Forget the compiled models of :func:`build_model` (e.g. after editing the MJCF files: the cache
    reads each file once per setting)."""
    with _compiled_lock:
        _compiled.clear()


def build_model(vehicle: str, physics: PhysicsOptions, model_params: Any = None) -> mujoco.MjModel:
    """The MuJoCo model of ``vehicle`` for ``physics``: ``load_spec`` with the controller's lengths,
    the friction and overrides; timestep and integrator; one contact sensor per wheel. A new model
    on every call (from a cache of the last :data:`MODEL_CACHE_SIZE` compiled ones; robots are
    compiled every time, their files may change)."""
    return _compiled_model(vehicle, physics, model_params).model()


def _compiled_model(vehicle: str, physics: PhysicsOptions, model_params: Any = None) -> _CompiledModel:
    """:func:`build_model`'s compiled model and spec, cached by the values of every input it reads
    (bad input raises on every call: only models that built are kept)."""
    lengths = dataclasses.asdict(model_params) if model_params is not None else {}
    _check_build(vehicle, physics, lengths)
    try:
        key = _cache_key((vehicle, lengths, physics.friction, physics.model_overrides, physics.true_lengths,
                          physics.timestep, physics.integrator)) if physics.robot is None else None
    except TypeError:   # a value not known to compare by value: not cached
        key = None
    with _compiled_lock:
        hit = _compiled.get(key) if key is not None else None
        if hit is not None:
            _compiled.move_to_end(key)
            return hit
    built = _compile(vehicle, physics, lengths)
    if key is not None:
        with _compiled_lock:
            _compiled[key] = built
            while len(_compiled) > MODEL_CACHE_SIZE:
                _compiled.popitem(last=False)
    return built


def _cache_key(value: Any) -> Hashable:
    """A hashable stand-in for a build input, equal only for inputs of the same types and the same
    bits (``True`` and ``1``, ``0.0`` and ``-0.0`` differ); TypeError for any other kind of value."""
    if value is None or isinstance(value, (bool, int, str)):
        return type(value), value
    if isinstance(value, np.generic):
        return type(value), value.tobytes()
    if isinstance(value, float):
        return type(value), struct.pack("<d", value)
    if isinstance(value, (tuple, list)):
        return type(value), tuple(_cache_key(v) for v in value)
    if isinstance(value, Mapping):
        return type(value), tuple((_cache_key(k), _cache_key(v)) for k, v in value.items())
    raise TypeError(f"no cache key for {type(value).__name__}")


def _check_build(vehicle: str, physics: PhysicsOptions, lengths: Mapping[str, float]) -> None:
    """BadParameterError / UnknownNameError for overrides and true lengths the model cannot take."""
    for key in physics.model_overrides:
        if key in lengths:
            raise errors.BadParameterError(
                f"model override {key!r} is a length of the kinematic model: set it in the controller's model "
                f"parameters, so that the law and the MJCF agree")
        if key not in parameter_names(vehicle):
            raise errors.unknown_name(f"parameter of MuJoCo model {vehicle}", key, parameter_names(vehicle))
    for key, val in physics.true_lengths.items():
        if key not in lengths:
            raise errors.unknown_name(f"length of the {vehicle} model (true_lengths)", key, tuple(lengths))
        if not (isinstance(val, (int, float)) and not isinstance(val, bool) and math.isfinite(val) and val > 0):
            raise errors.BadParameterError(f"true length {key} must be a finite number > 0 [m], got {val!r}")


def _compile(vehicle: str, physics: PhysicsOptions, lengths: Mapping[str, Any]) -> _CompiledModel:
    """Load the spec (or the robot's), set timestep and integrator, add the contact sensors, compile;
    BadParameterError if the timestep is too long for the contact."""
    params: dict[str, Any] = {**lengths, **{k: float(v) for k, v in physics.true_lengths.items()}}
    if physics.robot is not None:
        spec = _robot_spec(vehicle, physics)
    else:
        spec = load_spec(vehicle, friction=physics.friction, **params, **physics.model_overrides)
    spec.option.timestep = physics.timestep
    spec.option.integrator = INTEGRATORS[physics.integrator]
    add_contact_sensors(spec, vehicle)
    model = spec.compile()
    floor_tc = float(model.geom("floor").solref[0])
    if floor_tc > 0 and physics.timestep > 0.5 * floor_tc:
        raise errors.BadParameterError(
            f"physics timestep ({physics.timestep:g}) must be <= half the contact time constant "
            f"(solref {floor_tc:g}); MuJoCo would silently soften the contact to 2 * timestep: "
            f"lower the timestep or raise solref")
    return _CompiledModel(model, spec)


def _robot_spec(vehicle: str, physics: PhysicsOptions) -> mujoco.MjSpec:
    """The spec of ``physics.robot`` (a binding of ``vehicle``); MJCF parameters are the shipped models'."""
    robot = physics.robot
    if robot.vehicle != vehicle:
        raise errors.BadParameterError(f"robot binding {robot.binding} binds vehicle {robot.vehicle!r}, "
                                       f"not {vehicle!r}")
    if physics.model_overrides or physics.true_lengths:
        given = ", ".join([*physics.model_overrides, *physics.true_lengths])
        raise errors.BadParameterError(f"MJCF parameters ({given}) are settings of the shipped models; a robot "
                                       f"binding ({robot.binding}) takes its model as it is")
    return robot_spec(robot, friction=physics.friction)


# --- engines: N simulations of one model -----------------------------------------------------------


class Engine(abc.ABC):
    """N simulations of one model, or of one model per run compiled from one spec (same sizes, other
    values: ``models``), read and written as (N, ...) arrays of MjData fields."""

    def __init__(self, model: mujoco.MjModel, n: int, models: Sequence[mujoco.MjModel] | None = None):
        self.model, self.n = model, n
        self.models = [model] * n if models is None else list(models)
        if len(self.models) != n:
            raise errors.BadShapeError(f"an engine of {n} runs needs {n} models, got {len(self.models)}")

    @abc.abstractmethod
    def get(self, field: str) -> np.ndarray:
        """A copy of MjData ``field`` of every run, (N, ...) floats."""

    def view(self, field: str) -> np.ndarray:
        """MjData ``field`` of every run (N, ...), without a copy where the engine can: valid until the
        next :meth:`step`, not to be written (default: :meth:`get`)."""
        return self.get(field)

    @abc.abstractmethod
    def set(self, field: str, values: np.ndarray, ids: np.ndarray | None = None) -> None:
        """Write row i of ``values`` (N, ...) to MjData ``field`` of run i, for the runs ``ids`` (None: all)."""

    @abc.abstractmethod
    def set_time(self, t: float) -> None:
        """Set the clock of every run."""

    @abc.abstractmethod
    def warnings(self) -> np.ndarray:
        """MuJoCo's warning counters of every run (N, mjNWARNING)."""

    @abc.abstractmethod
    def step(self, active: np.ndarray, nstep: int) -> None:
        """Advance the runs where ``active`` (N,) by ``nstep`` physics steps; MuJoCo errors go to
        :meth:`sim_error`."""

    def sim_error(self) -> dict[int, str]:
        """{run: MuJoCo error message} of the last :meth:`step`."""
        return {}


class LoopEngine(Engine):
    """One MjData per run, ``mj_step(m_i, d_i, nstep=k)``; also wraps MjData made elsewhere (dm_control)."""

    def __init__(self, model: mujoco.MjModel, n: int, datas: list[mujoco.MjData] | None = None,
                 models: Sequence[mujoco.MjModel] | None = None):
        super().__init__(model, n, models)
        self.datas = datas if datas is not None else [mujoco.MjData(m) for m in self.models]
        self._errors: dict[int, str] = {}

    def get(self, field: str) -> np.ndarray:
        if self.n == 1:
            return np.array(getattr(self.datas[0], field)[None], dtype=float)
        return np.stack([np.array(getattr(d, field), dtype=float) for d in self.datas])

    def view(self, field: str) -> np.ndarray:
        if self.n == 1:
            arr: np.ndarray = getattr(self.datas[0], field)[None]
            return arr
        return self.get(field)

    def set(self, field: str, values: np.ndarray, ids: np.ndarray | None = None) -> None:
        for i in (range(self.n) if ids is None else ids):
            getattr(self.datas[i], field)[...] = values[i]

    def set_time(self, t: float) -> None:
        for d in self.datas:
            d.time = t

    def warnings(self) -> np.ndarray:
        if self.n == 1:
            return np.array(self.datas[0].warning.number)[None]
        return np.stack([np.array(d.warning.number) for d in self.datas])

    def step(self, active: np.ndarray, nstep: int) -> None:
        self._errors = {}
        for i in active.nonzero()[0]:
            try:
                mujoco.mj_step(self.models[i], self.datas[i], nstep=nstep)
            except mujoco.FatalError as exc:  # mju_error inside MuJoCo
                self._errors[int(i)] = str(exc)

    def sim_error(self) -> dict[int, str]:
        return self._errors


class BatchEngine(Engine):
    """``mujoco.batch.Batch``: the N state rows stepped on C threads (per-run models through
    ``Batch.set_models``, which needs the same sizes; no field is ``expand``-ed, which cannot be
    combined with it)."""

    def __init__(self, model: mujoco.MjModel, n: int, threads: int, models: Sequence[mujoco.MjModel] | None = None):
        super().__init__(model, n, models)
        self.batch = mujoco.batch.Batch(model, n, nthread=threads)
        if any(m is not model for m in self.models):
            self.batch.set_models(self.models)
        # a derived field bound between calls reads zero until the next call: bind before stepping;
        # the views stay valid (bound once: a bind costs more than the copy)
        self._views = {name: self.batch.bind(name) for name in ("qpos", "qvel", "ctrl", "sensordata")}
        self._errors: dict[int, str] = {}

    def _view(self, field: str) -> np.ndarray:
        view = self._views.get(field)
        return self.batch.bind(field) if view is None else view

    def get(self, field: str) -> np.ndarray:
        return np.array(self._view(field), dtype=float)

    def view(self, field: str) -> np.ndarray:
        return self._view(field)

    def set(self, field: str, values: np.ndarray, ids: np.ndarray | None = None) -> None:
        view = self._view(field)
        if ids is None:
            view[...] = values
        else:
            view[ids] = values[ids]

    def set_time(self, t: float) -> None:
        self.batch.bind("time")[...] = t

    def warnings(self) -> np.ndarray:
        return np.array(self.batch.warning[..., 1])

    def step(self, active: np.ndarray, nstep: int) -> None:
        self._errors = {}
        try:
            self.batch.step(ids=active, nstep=nstep)
        except mujoco.batch.SimulationError as exc:
            self._errors = {int(i): self.batch.error(int(i)) for i in exc.ids}

    def sim_error(self) -> dict[int, str]:
        return self._errors


def make_engine(model: mujoco.MjModel, n: int, physics: PhysicsOptions,
                models: Sequence[mujoco.MjModel] | None = None) -> Engine:
    """The engine of ``physics.engine`` for ``n`` runs (``auto``: one MjData for n = 1, else a batch);
    ``models``: run i's model (compiled from the same spec as ``model``), None: ``model`` for all."""
    use_batch = physics.engine == "batch" or (physics.engine == "auto" and n > 1)
    if use_batch:
        return BatchEngine(model, n, physics.threads, models)
    return LoopEngine(model, n, models=models)


def settle(engine: Engine, reader: VehicleState, servo: Servo, q0: np.ndarray,
           steps: int) -> tuple[np.ndarray, dict[int, str]]:
    """Put every run at rest in kinematic state ``q0`` (N, n) on the ground: place it
    (``VehicleState.initial_qpos``), simulate ``steps`` physics steps with the wheels held and the
    steering at its angles (``Servo.hold``), move it back horizontally onto q0's (x, y, heading),
    zero the velocities and the clock.

    Returns the measured state afterwards (N, n) and {run: reason} of the runs that diverged while
    settling (a MuJoCo warning or error; e.g. absurd servo gains): those keep the placed state.
    Raises BadParameterError if a run settles away from its q0 by more than :data:`SETTLE_TOL` in a
    state (e.g. a jackknifed trailer whose wheels collide with the tractor): that q0 is not physical.
    """
    model = engine.model
    raw = servo.hold(q0, clip=False)
    low, high = np.array(servo.plant.ctrl_low), np.array(servo.plant.ctrl_high)
    for i, c in zip(*np.nonzero((raw < low) | (raw > high)), strict=False):
        raise errors.BadParameterError(
            f"q0 = {q0[i].tolist()} cannot be realised in MuJoCo: it needs {servo.plant.actuators[c]} at "
            f"{raw[i, c]:.6g} rad, outside its servo's ctrlrange [{low[c]:g}, {high[c]:g}]")
    qpos = reader.initial_qpos(q0, model.qpos0)
    engine.set("qpos", qpos)
    engine.set("qvel", np.zeros((engine.n, model.nv)))
    engine.set("ctrl", servo.hold(q0))
    failed: dict[int, str] = {}
    if steps > 0:
        engine.step(np.ones(engine.n, dtype=bool), steps)
        warn = engine.warnings()
        for i, msg in engine.sim_error().items():
            failed[i] = f"MuJoCo error: {msg}"
        for i in np.flatnonzero(np.any(warn > 0, axis=1)):
            failed.setdefault(int(i), f"{_warning_names(warn[i])} (MuJoCo resets a diverged state silently)")
        settled = reader.aligned_qpos(engine.get("qpos"), q0)
        ok = np.array([i not in failed for i in range(engine.n)])
        engine.set("qpos", np.where(ok[:, None], settled, qpos))
        engine.set("qvel", np.zeros((engine.n, model.nv)))
    engine.set_time(0.0)
    q = reader.read(engine.get("qpos"), previous=q0)
    gap = np.abs(reader.kin.state_error(q, q0))
    for i in np.flatnonzero(np.any(gap > SETTLE_TOL, axis=1)):
        if int(i) not in failed:
            c = int(np.argmax(gap[i]))
            why = ("parts of the vehicle collide, e.g. a jackknifed trailer?" if reader.layout.hitch else
                   "the vehicle did not come to rest at q0 under these contact and integrator settings")
            raise errors.BadParameterError(
                f"q0 = {q0[i].tolist()} cannot be realised in MuJoCo: after settling on the ground "
                f"{reader.kin.state_names[c]} = {q[i, c]:.6g} ({why})")
    return q, failed


def _warning_names(counts: np.ndarray) -> str:
    return ", ".join(f"MuJoCo warning {WARNINGS[w]}" for w in np.flatnonzero(counts > 0))


# --- the closed loop ----------------------------------------------------------------------------------


def simulate_physics(ctrl: Controller, q0: Any, *, options: SimOptions | None = None,
                     physics: PhysicsOptions | None = None, recorder: StateRecorder | None = None,
                     rows: Sequence[PhysicsOptions] | None = None,
                     progress: PeriodCallback | None = None) -> BatchResult:
    """Closed loop of ``ctrl`` on the MuJoCo model of its vehicle from ``q0`` ((n,) or (N, n), physical order).

    ``rows``: one :class:`PhysicsOptions` per initial state, for a batch of runs on different MuJoCo
    model *values* and noise: they may differ in :data:`ROW_FIELDS` (friction, MJCF parameters such as
    ``wheel_kv``, ``solref``, force limits and the payload, noise_std, seed) and must equal ``physics``
    (default: ``rows[0]``) in :data:`SHARED_FIELDS`; engine and threads are ``physics``'s. One MjModel
    per distinct model setting (``mujoco.batch.Batch.set_models``; compiled once and kept, see
    :func:`build_model`); the servo layer's lags and the weight of ``max_normal_force_over_weight``
    are each run's own. Row i of the result is bit for bit the run of ``rows[i]`` from ``q0[i]`` alone.

    ``options``: horizon, ``dt`` (the control period), verdict tolerances (``SimOptions.substeps`` is
    not used: MuJoCo steps at ``physics.timestep``; ``mode`` must be ``sampled``).
    ``progress``: called with the number of control periods done every
    :data:`~nh_mujoco.progress.PERIOD_BLOCK` periods (e.g. a :class:`~nh_mujoco.progress.Progress`'s ``update``).
    ``recorder``: a :class:`~nh_mujoco.physics.record.StateRecorder` that receives the full MuJoCo
    state (qpos, qvel) of every run from t = 0 at its rate (for replay and video); the results do not
    depend on it.

    Raises typed errors (subclasses of ``ValueError``) for bad input: options out of range, ``dt`` not
    an integer multiple of the timestep, ``q0`` not finite, of the wrong shape, in a singular set, or
    not realisable by the vehicle (steering beyond its servo's range, parts colliding).
    """
    opt = SimOptions() if options is None else options
    if physics is None:
        physics = rows[0] if rows else PhysicsOptions()
    phy = physics
    opt.validate()
    if opt.mode != "sampled":
        raise errors.BadParameterError(f"the physics runner is sampled-data only; got mode {opt.mode!r}")
    kin = ctrl.model
    if not kin.vehicle or kin.name not in LAYOUTS:
        raise errors.BadParameterError(f"model {kin.name!r} has no MuJoCo vehicle")
    phy.validate(kin.state_names)
    steps_per_period(opt.dt, phy.timestep)
    q0 = check_q0(kin, q0)
    per_run = check_rows(phy, rows, len(q0))
    for row in per_run if rows is not None else ():
        row.validate(kin.state_names)
    for row in per_run[:1] if rows is None else per_run:
        check_latency(row.latency, opt.n_samples, opt)
    check_not_singular(ctrl, q0)
    loop = PhysicsLoop(ctrl, q0, opt, phy, recorder, per_run)
    loop.progress = progress
    return loop.run()


class PhysicsLoop:
    """One call of :func:`simulate_physics` (validated inputs): the model, servo, engine and settled
    initial state (``__init__``), then per control period ``k`` the phases :meth:`measure`,
    :meth:`command`, :meth:`step`, :meth:`check`; :meth:`result` decodes the per-period records.
    Stops go through :attr:`ledger` (a :class:`~nh_mujoco.ideal.ledger.RunLedger`, as the ideal loop).
    """

    def __init__(self, ctrl: Controller, q0: np.ndarray, opt: SimOptions, phy: PhysicsOptions,
                 recorder: StateRecorder | None, rows: Sequence[PhysicsOptions] | None = None):
        kin = self.kin = ctrl.model
        self.ctrl, self.opt, self.phy, self.recorder = ctrl, opt, phy, recorder
        self.progress: PeriodCallback | None = None
        N, K, n, m = len(q0), opt.n_samples, kin.n, kin.m
        self.rows = rows = [phy] * N if rows is None else list(rows)
        self.nstep = steps_per_period(opt.dt, phy.timestep)
        # one model per distinct model setting (friction, MJCF parameters), shared by the runs that have it
        built: dict[str, tuple[mujoco.MjModel, _CompiledModel]] = {}
        for row in rows:
            key = _model_key(row)
            if key not in built:
                compiled = _compiled_model(kin.name, row, ctrl.model_params)
                built[key] = compiled.model(), compiled
        model, first = built[_model_key(rows[0])]
        models = [built[_model_key(row)][0] for row in rows]
        distinct = [mj for mj, _ in built.values()]
        if recorder is not None and len(distinct) > 1:
            raise errors.BadParameterError("a recorded batch must share one MuJoCo model (friction and MJCF "
                                           "parameters): record its runs one model at a time")
        for other in distinct:
            if not np.array_equal(other.qpos0, model.qpos0):
                raise errors.BadParameterError("the runs of a batch must share the model's initial pose qpos0")
        self.reader = VehicleState(model, models if len(distinct) > 1 else None)
        self.contacts = WheelContacts(model)
        self.weights = [vehicle_weight(mj) for mj in models]   # run i's weight [N] (payload)
        plants = {id(mj): compiled.plant() for mj, compiled in built.values()}
        limits = [row.servo for row in rows]
        self.servo = servo = make_servo(plants[id(model)], phy.servo if len(set(limits)) == 1 else limits)
        if len(distinct) > 1 and len(set(plants.values())) > 1:
            servo.use_plants([plants[id(mj)] for mj in models])
        self.servo = servo = wrap_servo(servo, model)   # PI loops on a robot's torque wheels (physics.robots)
        self.engine = engine = make_engine(model, N, phy, models if len(distinct) > 1 else None)
        servo.reset(q0, opt.dt)
        q, unsettled = settle(engine, self.reader, servo, q0, int(round(phy.settle_time / phy.timestep)))
        self.q = q   # the true measured state after the last period stepped (N, n)

        self.noise = _noise(rows, kin.state_names, K)
        # the delay line: the measured states of the last max(latency) + 1 periods, newest last; run i
        # reads its own latency's entry (one group of runs per distinct latency)
        latency = np.array([row.latency for row in rows])
        self.history = collections.deque([q] * (int(latency.max()) + 1), maxlen=int(latency.max()) + 1)
        self.delays = [(len(self.history) - 1 - int(d), np.flatnonzero(latency == d)) for d in np.unique(latency)]

        self.t = np.arange(K + 1) * opt.dt
        self.Q = np.empty((N, K + 1, n))
        self.U = np.zeros((N, K + 1, m))
        self.Q[:, 0] = q
        self.applied = np.zeros((N, K + 1, m))
        # per-period raw records, decoded after the loop (_held): servo flags, which runs were still
        # running after the step, the servo's steering command states and the contact sensor columns
        self.flags_rec = np.zeros((K + 1, len(servo.all_limits), N), dtype=bool)
        self.still_rec = np.zeros((K, N), dtype=bool)
        self.steer_col = {name: c for c, name in enumerate(kin.steering_states)}
        self.steer_rec = np.zeros((K, len(self.steer_col), N))
        self.contact_rec = np.empty((K, N, len(self.contacts.columns)))   # row k written in period k
        self.done = 0   # periods whose physics step ran (records 0 .. done-1 are filled)
        self.slip0, self.normal0 = self.contacts.read(engine.get("sensordata"))
        self.steer0 = np.stack([kin.get(q0, name) for name in kin.steering_states]) if self.steer_col \
            else np.zeros((0, N))
        self.ledger = RunLedger(N, K)
        self.sets, self.params = singular_sets_of(ctrl), ctrl.model_params
        for i, why in unsettled.items():
            self.ledger.stop(i, 0, "diverged", f"{why} while settling the initial state on the ground")
        self.warn0 = engine.warnings()
        self.chunks = [self.nstep]
        if recorder is not None:
            recorder.start(kin.name, first.xml())
            recorder.append(0.0, engine.get("qpos"), engine.get("qvel"))
            self.chunks = recorder.chunks(self.nstep, phy.timestep)
        ctrl.reset(q, opt.dt)
        self.upright_min = math.cos(math.radians(TIP_LIMIT_DEG))
        self.codes = fault_codes(N)   # each run's fault in the last period (physics.kernels.FAULTS)
        self.fault_checks = (self.reader.quat_address, float(opt.blowup), self.upright_min,
                             self.contacts.depth_columns, PENETRATION_LIMIT, self.contacts.hull_columns)
        self.ctrl_mj = np.zeros((N, model.nu))
        # the driven wheels' speeds, updated each period (C order: the servo takes them without a copy)
        self.wheels = np.ascontiguousarray(self.reader.wheel_speeds(engine.get("qvel")))

    def run(self) -> BatchResult:
        """All K periods (until every run has stopped), then the result."""
        ledger, Q = self.ledger, self.Q
        with np.errstate(all="ignore"):
            for k in range(self.opt.n_samples):
                if self.progress is not None and k and k % PERIOD_BLOCK == 0:
                    self.progress(PERIOD_BLOCK)
                self.command(k, self.measure(k))
                if not ledger.any_active():
                    Q[:, k + 1:] = self.q[:, None]
                    break
                errs, qpos, qvel = self.step(k)
                self.check(k, errs, qpos, qvel)
                if not ledger.any_active():
                    Q[:, k + 2:] = self.q[:, None]
                    break
            return self.result()

    def measure(self, k: int) -> np.ndarray:
        """The state the controller and the servo see in period ``k``: the measured state ``latency``
        periods old, plus the noise (N, n)."""
        if len(self.delays) == 1:
            q_seen: np.ndarray = self.history[0] + self.noise[k]
            return q_seen
        delayed = np.empty_like(self.q)
        for entry, runs in self.delays:
            delayed[runs] = self.history[entry][runs]
        return delayed + self.noise[k]

    def command(self, k: int, q_seen: np.ndarray) -> None:
        """Period ``k``'s command from the controller, through the servo layer into the actuator
        controls of the active runs; a run whose command is not finite stops as ``diverged`` at row
        ``k`` (its period is not stepped)."""
        ledger, t, servo = self.ledger, self.t, self.servo
        u = self.ctrl.step(t[k], q_seen)
        self.U[:, k] = u
        if not np.isfinite(u).all():
            finite = np.isfinite(u).all(axis=1)
            ledger.stop(ledger.active & ~finite, k, "diverged", f"non-finite input from the controller at t={t[k]:.6g}")
        wheels = self.wheels
        if ledger.all_active:   # the usual period: every run is commanded
            self.ctrl_mj = servo.command(t[k], q_seen, u, wheel_speeds=wheels)
            self.engine.set("ctrl", self.ctrl_mj)
        else:
            active = ledger.active
            ctrl_new = servo.command(t[k], q_seen, np.where(active[:, None], u, 0.0), wheel_speeds=wheels)
            self.ctrl_mj = np.where(active[:, None], ctrl_new, self.ctrl_mj)
            self.engine.set("ctrl", self.ctrl_mj, active.nonzero()[0])
        self.applied[:, k] = servo.applied
        self.flags_rec[k] = servo.flags_array

    def step(self, k: int) -> tuple[dict[int, str], np.ndarray, np.ndarray]:
        """MuJoCo advances the active runs by one control period (recording the states after each chunk
        if a recorder is given). Returns {run: MuJoCo error} and qpos, qvel after the period."""
        engine, active = self.engine, self.ledger.active
        if self.recorder is None:
            engine.step(active, self.nstep)
            errs = engine.sim_error()
            qpos, qvel = engine.view("qpos"), engine.view("qvel")   # read in this period only
        else:   # the state after the last chunk is the state after the period
            errs, qpos, qvel = _step_recorded(engine, active, self.chunks, self.recorder, self.t[k], self.phy.timestep)
        return errs, qpos, qvel

    def check(self, k: int, errs: dict[int, str], qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Stop the runs that diverged in period ``k`` (at row ``k``: a MuJoCo error or warning, a
        non-finite or huge state, a tipped chassis) or entered a singular set (at row ``k + 1``); write
        row ``k + 1`` (stopped runs repeat their last valid state) and the period's records."""
        ledger, t, engine = self.ledger, self.t, self.engine
        q = self.q
        warn = engine.warnings()
        sensors = engine.view("sensordata")
        q_next = np.empty_like(q)
        faults = after_period(qpos, qvel, sensors, warn, self.warn0, q, self.reader.kernel_args, self.fault_checks,
                              self.contacts.columns, self.reader.drive_dofs, q_next, self.codes, self.contact_rec[k],
                              self.wheels)
        if errs or faults:
            self._stop_diverged(k, errs, warn, sensors)
        still = self.still_rec[k]   # the runs whose step is valid: row k+1 is q_next
        still[:], all_still = ledger.active, ledger.all_active
        ledger.mark_singular(self.sets, self.params, q, q_next, k + 1, t[k + 1])
        self.q = q = q_next if all_still else np.where(still[:, None], q_next, q)
        self.Q[:, k + 1] = q
        self.steer_rec[k] = self.servo.steering_array.T
        self.done = k + 1
        self.history.append(q)   # the oldest state drops out

    def _stop_diverged(self, k: int, errs: dict[int, str], warn: np.ndarray, sensors: np.ndarray) -> None:
        """Stop, as ``diverged`` at row ``k``, the active runs with a MuJoCo error or a fault of period
        ``k`` (:attr:`codes`, from :func:`~nh_mujoco.physics.kernels.period_faults`: a MuJoCo warning, a
        non-finite or huge state, a tipped chassis or non-physical contact, i.e. a hull geom on the
        floor or a wheel deeper in it than :data:`PENETRATION_LIMIT`); the first of these names the
        reason."""
        ledger, t = self.ledger, self.t
        bad = self.codes != 0
        if errs:
            bad[list(errs)] = True
        bad &= ledger.active
        for i in bad.nonzero()[0]:
            fault = FAULTS[self.codes[i]]
            if i in errs:
                why = f"MuJoCo error: {errs[i]}"
            elif fault == "warning":
                why = f"{_warning_names(warn[i] - self.warn0[i])} (MuJoCo resets a diverged state silently)"
            elif fault == "non-finite":
                why = "non-finite physics state"
            elif fault == "huge":
                why = f"state beyond {self.opt.blowup:g}"
            elif fault == "tipped":
                why = f"the vehicle tipped over (chassis tilted more than {TIP_LIMIT_DEG:g} deg)"
            elif fault == "hull":
                geom = self.contacts.hull[int(np.argmax(self.contacts.hull_contact(sensors[i])[0]))]
                why = f"non-physical contact: the {geom} touched the floor"
            else:
                depth = self.contacts.penetration(sensors[i])[0]
                w = int(np.argmax(depth))
                why = (f"non-physical contact: {self.contacts.wheels[w]} {1e3 * depth[w]:.3g} mm into the floor "
                       f"(more than {1e3 * PENETRATION_LIMIT:g} mm)")
            # the period that diverged was stepped: its command is kept
            ledger.stop(i, k, "diverged", f"{why} during [{t[k]:.6g}, {t[k + 1]:.6g}] s", keep_command=True)

    def result(self) -> BatchResult:
        """The :class:`BatchResult`: the records decoded into the ``extra`` columns (values of periods
        not stepped held or zeroed), the commands held after each run's last, the metrics."""
        K, done, ledger = self.opt.n_samples, self.done, self.ledger
        flags = np.ascontiguousarray(self.flags_rec.transpose(1, 2, 0), dtype=float)   # (limits, N, K+1)
        sat = dict(zip(self.servo.all_limits, flags, strict=True))
        steer = _held(self.steer0.T, self.steer_rec.transpose(0, 2, 1), self.still_rec, done, K)
        steer_cmd = {name: np.ascontiguousarray(steer[:, :, c]) for name, c in self.steer_col.items()}
        slip_rec, normal_rec = self.contacts.decode(self.contact_rec[:done])
        slip = _held(self.slip0, slip_rec, self.still_rec, done, K)
        # the largest wheel force of each row, taken before the rows are held (held rows are copies)
        normal_max = _held(self.normal0.max(axis=1), normal_rec.max(axis=2), self.still_rec, done, K)
        ledger.hold_last_command(self.U)
        ledger.hold_last_command(self.applied)
        for d in sat.values():          # no limit acts in periods that were not stepped
            ledger.zero_after_last_command(d)
        for arr in (slip, normal_max, *steer_cmd.values()):
            ledger.hold_after_stop(arr)
        extra, extra_metrics = self.outputs(sat, steer_cmd, slip, normal_max)
        return assemble_result(self.ctrl, self.opt, self.t, self.Q, self.U, ledger.stop_index, ledger.status,
                               ledger.reason, extra=extra, extra_metrics=extra_metrics)

    def outputs(self, sat: dict[str, np.ndarray], steer_cmd: dict[str, np.ndarray], slip: np.ndarray,
                normal_max: np.ndarray) -> tuple[dict[str, np.ndarray], dict[str, list[Any]]]:
        """Extra columns {name: (N, K+1)} and per-run metrics {name: list of N}; ``normal_max`` (N, K+1)
        is the largest wheel normal force of each row."""
        kin, contacts, stop = self.kin, self.contacts, self.ledger.stop_index
        extra = {f"{name}_applied": self.applied[:, :, c] for c, name in enumerate(kin.input_names)}
        extra.update({f"{name}_command": arr for name, arr in steer_cmd.items()})
        extra.update({f"sat_{name}": arr for name, arr in sat.items()})
        extra.update({f"slip_{w}": slip[:, :, c] for c, w in enumerate(contacts.wheels)})
        extra["normal_force_max"] = normal_max
        stepped = (self.ledger.last_command + 1).tolist()   # control periods actually stepped
        # rows after a run's last command are 0 (zero_after_last_command): the row sums count its periods
        counts = {name: arr.sum(axis=1).astype(int).tolist() for name, arr in sat.items()}
        slip_max, slip_rms, normal_top = _run_maxima(slip, normal_max, stop)
        metrics: dict[str, list[Any]] = {key: [] for key in (
            "saturation_count", "saturation_fraction", "max_slip_speed", "rms_slip_speed",
            "max_normal_force_over_weight", "physics_steps")}
        for i, steps in enumerate(stepped):
            run_counts = {name: c[i] for name, c in counts.items()}
            metrics["saturation_count"].append(run_counts)
            metrics["saturation_fraction"].append({name: c / max(steps, 1) for name, c in run_counts.items()})
            metrics["max_slip_speed"].append(dict(zip(contacts.wheels, slip_max[i], strict=True)))
            metrics["rms_slip_speed"].append(dict(zip(contacts.wheels, slip_rms[i], strict=True)))
            metrics["max_normal_force_over_weight"].append(float(normal_top[i] / self.weights[i]))
            metrics["physics_steps"].append(steps * self.nstep)
        return extra, metrics


def _noise(rows: Sequence[PhysicsOptions], names: tuple[str, ...], K: int) -> np.ndarray:
    """(K, N, n): period k's noise of every run, run i's from ``default_rng([seed_i, 0])`` (as alone);
    without noise in any run, a read-only (K, N, n) view of zeros."""
    N, n = len(rows), len(names)
    noise = None
    for i, row in enumerate(rows):
        if not row.noise_std:
            continue
        std = np.array([float(row.noise_std.get(name, 0.0)) for name in names])
        if np.any(std > 0):
            noise = np.zeros((K, N, n)) if noise is None else noise
            noise[:, i] = np.random.default_rng([row.seed, 0]).standard_normal((K, n)) * std
    return noise if noise is not None else np.broadcast_to(np.zeros((N, n)), (K, N, n))


def _run_maxima(slip: np.ndarray, normal_max: np.ndarray,
                stop: np.ndarray) -> tuple[list[list[float]], list[list[float]], np.ndarray]:
    """Per run i over its rows 1..stop[i] (row 0 if it stopped there): the largest slip speed and its
    rms (each a list of N lists of W floats) from ``slip`` (N, K+1, W), and the largest of
    ``normal_max`` (N, K+1) over rows 0..stop[i] (N,). The runs of one stop row together: each rms is
    the mean of a contiguous row of squares, as ``np.mean`` of that run's column alone."""
    N, W = len(stop), slip.shape[2]
    slip_max, slip_rms, top = np.empty((N, W)), np.empty((N, W)), np.empty(N)
    stops = np.unique(stop).tolist()
    for j in stops:
        runs = np.flatnonzero(stop == j) if len(stops) > 1 else slice(None)   # every run: no copy
        rows = slice(1, j + 1) if j > 0 else slice(0, 1)
        cols = np.ascontiguousarray(slip[runs, rows].transpose(0, 2, 1))   # (R, W, rows)
        slip_max[runs] = cols.max(axis=2)
        squares = np.square(cols, out=cols)
        slip_rms[runs] = np.sqrt(np.add.reduce(squares, axis=2) / squares.shape[2])
        top[runs] = normal_max[runs, :j + 1].max(axis=1)
    return [[float(v) for v in row] for row in slip_max], [[float(v) for v in row] for row in slip_rms], top


def _step_recorded(engine: Engine, active: np.ndarray, chunks: list[int], recorder: StateRecorder,
                   t0: float, timestep: float) -> tuple[dict[int, str], np.ndarray, np.ndarray]:
    """One control period as ``chunks`` physics steps, recording the state after each; a run with a
    MuJoCo error is not stepped further. Returns {run: error} (as ``engine.sim_error``) and the final
    qpos, qvel (N, nq), (N, nv)."""
    errs: dict[int, str] = {}
    going = active.copy()
    done = 0
    for part in chunks:
        engine.step(going, part)
        for i, msg in engine.sim_error().items():
            errs.setdefault(i, msg)
            going[i] = False
        done += part
        qpos, qvel = engine.get("qpos"), engine.get("qvel")
        recorder.append(t0 + done * timestep, qpos, qvel)
    return errs, qpos, qvel


def _held(first: np.ndarray, rec: np.ndarray, still: np.ndarray, done: int, K: int) -> np.ndarray:
    """(N, K+1, ...) series from the value at row 0 ``first`` (N, ...) and the per-period records ``rec``
    (>= done, N, ...): row k+1 is ``rec[k]`` where ``still[k]`` (the run was still going after period
    k's step), else row k again (a stopped run holds its last value); rows after ``done`` are 0. The
    loop ``out[:, k+1] = where(still[k], rec[k], out[:, k])``, as copies of the same values."""
    N = len(first)
    out = np.empty((N, K + 1) + first.shape[1:])
    out[:, 0] = first
    out[:, done + 1:] = 0.0
    if done:
        out[:, 1:done + 1] = rec[:done].swapaxes(0, 1)
        held = np.flatnonzero(~still[:done].all(axis=0))   # the runs with a row that repeats an earlier one
        if held.size:
            full = np.concatenate([first[held][None], rec[:done, held]], axis=0)   # (done+1, H, ...)
            src = np.maximum.accumulate(np.where(still[:done, held], np.arange(1, done + 1)[:, None], 0), axis=0)
            out[held, 1:done + 1] = full[src, np.arange(held.size)].swapaxes(0, 1)
    return out
