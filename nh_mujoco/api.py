"""The Python API behind ``nh-mujoco run``: names in, a finished run (and its files) out.

    >>> import nh_mujoco
    >>> run = nh_mujoco.simulate("unicycle", "aicardi", q0=[1.0, 1.0, 0.5], t_final=20, dt=0.01)
    >>> run.status, run.metrics["final_error_norm"]
    >>> run.save("out/aicardi")          # trajectory.csv, run.json, plot.png

``q0`` may be one state (n,) or a batch (N, n): a batch runs vectorised and
``run.result.run(i)`` gives each run.  ``q0_chained`` takes chained coordinates
instead (as the thesis's chapter 6 gives its initial conditions).
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import platform
from typing import Any, Mapping

import numpy as np

from nh_mujoco import controllers, errors
from nh_mujoco.controllers.base import controller_class
from nh_mujoco.ideal import BatchResult, RunResult, SimOptions
from nh_mujoco.ideal import simulate as simulate_ideal
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.base import make_params
from nh_mujoco.kinematics.chained import get_chained

BACKENDS = ("kinematic", "mujoco")
RUN_FORMAT = 2
"""Layout version of run directories (``format`` in run.json and comparison.json).  2: the error
budget's stages are named (``ideal``, ``mujoco``, ...) where 1 lettered them ``a`` .. ``e``
(run.json is the same in both).  Readers such as ``nh-mujoco render`` read formats 1 and 2
(``nh_mujoco.comparison.fileformat``) and refuse another version with a message."""

TRUE_PREFIX = "true_"
"""``--set true_l=1.1``: the MJCF vehicle's true length l when it differs from the law's (``l``)."""

# PhysicsOptions fields settable by --set (the servo limits and MJCF parameters are settable too)
PHYSICS_SCALARS = ("timestep", "integrator", "latency", "seed", "settle_time", "engine", "threads")


def versions() -> dict[str, str]:
    """Versions of nh_mujoco, Python and the dependencies, for the run record."""
    out = {"python": platform.python_version()}
    for dist in ("nh-mujoco", "numpy", "scipy", "matplotlib", "mujoco", "dm-control"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


def split_overrides(controller: str, vehicle: str, overrides: Mapping[str, Any],
                    backend: str = "kinematic") -> dict[str, dict]:
    """Sort ``name=value`` overrides by name into ``gains``, ``model`` (kinematic parameters) and, for
    the MuJoCo backend, ``servo`` (ServoLimits), ``mjcf`` (load_spec parameters) and ``physics``
    (PhysicsOptions scalars) and ``true_model`` (``true_<length>``: the MJCF's true length where it
    differs from the law's model parameter, a model-parameter error).  A name belongs to exactly one
    group; unknown names list the allowed."""
    cls = controller_class(controller, vehicle)
    groups: dict[str, set[str]] = {
        "gains": {f.name for f in dataclasses.fields(cls.Gains)},
        "model": {f.name for f in dataclasses.fields(get_model(vehicle).params_cls)},
    }
    if backend == "mujoco":
        from nh_mujoco.physics import parameter_names
        from nh_mujoco.servo import ServoLimits
        groups["servo"] = {f.name for f in dataclasses.fields(ServoLimits)}
        groups["mjcf"] = set(parameter_names(vehicle)) - groups["model"] - {"friction"}
        groups["physics"] = set(PHYSICS_SCALARS)
        groups["true_model"] = {TRUE_PREFIX + name for name in groups["model"]}
    out: dict[str, dict] = {g: {} for g in groups}
    allowed = set().union(*groups.values())
    for key, val in overrides.items():
        owners = [g for g, names in groups.items() if key in names]
        if not owners:
            raise errors.unknown_name(f"parameter of {controller} on {vehicle}", key, allowed)
        if len(owners) > 1:
            raise errors.UnknownNameError(f"parameter {key!r} is ambiguous: it names a {' and a '.join(owners)} "
                                          f"parameter; this is a bug of nh_mujoco")
        out[owners[0]][key] = val
    return out


@dataclasses.dataclass
class Run:
    """A finished closed-loop run (or batch) with its full configuration."""

    config: dict[str, Any]
    result: BatchResult
    recorder: Any = None     # physics.StateRecorder: the full MuJoCo states (record_states=...)
    reference: "Run | None" = None   # the ideal kinematic run of the same law and q0 (with_reference)

    def states(self, i: int = 0):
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
        """The run.json content of run ``i``: config, versions, verdict and metrics."""
        r = self.run(i)
        cfg = dict(self.config)
        cfg["q0"] = self.result.q[i, 0].tolist()
        if cfg.get("q0_chained") is not None:
            cfg["q0_chained"] = np.atleast_2d(cfg["q0_chained"])[i].tolist()
        out = {"format": RUN_FORMAT, "config": cfg, "versions": versions(), "status": r.status,
               "stop_reason": r.stop_reason, "t_stop": r.t_stop, "metrics": r.metrics}
        if self.reference is not None:
            ref = self.reference.run(i)
            out["ideal"] = {"status": ref.status, "stop_reason": ref.stop_reason, "t_stop": ref.t_stop,
                            "final_error_norm": ref.metrics["final_error_norm"]}
        return out

    def save(self, out, i: int = 0, *, force: bool = False):
        from nh_mujoco import results
        return results.write_run(out, self, i, force=force)


def simulate(vehicle: str, controller: str, q0: Any = None, *, q0_chained: Any = None,
             overrides: Mapping[str, Any] | None = None, gains: Mapping[str, Any] | None = None,
             model_params: Mapping[str, Any] | None = None, backend: str = "kinematic",
             friction: float | None = None, noise_std: Mapping[str, float] | None = None,
             record_states: float | None = None, with_reference: bool = False, **options: Any) -> Run:
    """Run ``controller`` on ``vehicle`` from ``q0`` (physical order) or ``q0_chained``.

    ``backend``: ``"kinematic"`` (the ideal model) or ``"mujoco"`` (the MJCF vehicle through the
    servo layer; ``friction`` sets the ground mu, ``noise_std`` seeded sensor noise per state).
    ``overrides`` are ``name=value`` pairs sorted by name (as ``--set``) into controller gains, model
    parameters and, for MuJoCo, servo limits, MJCF parameters and physics options; ``gains`` /
    ``model_params`` give the first two explicitly.  Remaining keyword arguments are
    :class:`~nh_mujoco.ideal.SimOptions` fields.

    ``record_states``: for the MuJoCo backend, record the full MuJoCo state at this rate [Hz] or
    faster (``run.states(i)``, saved as ``states.npz``: what ``nh-mujoco render`` replays).
    ``with_reference``: for the MuJoCo backend, also run the ideal kinematic loop of the same law,
    gains and q0 (``run.reference``, saved as ``trajectory_ideal.csv``: the ghost of a video).
    """
    model = get_model(vehicle)
    cls = controller_class(controller, vehicle)
    if backend not in BACKENDS:
        raise errors.unknown_name("backend", backend, BACKENDS)
    if backend == "kinematic" and (friction is not None or noise_std):
        raise errors.BadParameterError("friction and noise need --backend mujoco (the kinematic model has neither)")
    groups = split_overrides(controller, vehicle, overrides or {}, backend)
    g, mp = groups["gains"], groups["model"]
    g.update(gains or {})
    mp.update(model_params or {})
    gains_obj = make_params(cls.Gains, g, owner=f"controller {controller} on {vehicle}")
    params = model.params(**mp)
    if (q0 is None) == (q0_chained is None):
        raise errors.BadParameterError("give exactly one of q0 and q0_chained")
    if q0_chained is not None:
        cf = get_chained(vehicle)
        try:
            xc2 = np.atleast_2d(np.asarray(q0_chained, dtype=float))
        except (TypeError, ValueError):
            raise errors.BadParameterError(f"q0_chained must be numbers, got {q0_chained!r}") from None
        if xc2.ndim != 2 or xc2.shape[1] != cf.n:
            raise errors.BadShapeError(f"q0_chained for {vehicle} must have {cf.n} values "
                                       f"(x1..x{cf.n}), got shape {np.shape(q0_chained)}")
        if not np.all(np.isfinite(xc2)):
            raise errors.NonFiniteError(f"q0_chained must be finite, got {xc2.tolist()}")
        q0 = cf.from_chained(xc2, params)
    opt = SimOptions.from_kwargs(**options)
    ctrl = cls(gains=gains_obj, model_params=params)
    physics = recorder = reference = None
    if (record_states is not None or with_reference) and backend != "mujoco":
        raise errors.BadParameterError("record_states and with_reference need backend 'mujoco' (an ideal run's "
                                       "trajectory is its whole state)")
    if backend == "mujoco":
        from nh_mujoco.physics.record import StateRecorder
        from nh_mujoco.physics.runner import simulate_physics
        physics = physics_options(vehicle, groups, friction=friction, noise_std=noise_std)
        recorder = None if record_states is None else StateRecorder(record_states)
        if with_reference:   # first: it is cheap and checks q0 (singular sets) before MuJoCo runs
            reference = simulate(vehicle, controller, q0, gains=g, model_params=mp, **options)
        result = simulate_physics(ctrl, q0, options=opt, physics=physics, recorder=recorder)
    else:
        result = simulate_ideal(ctrl, q0, options=opt)
    config = {
        "vehicle": vehicle,
        "controller": controller,
        "controller_title": cls.title,
        "backend": backend,
        "gains": dataclasses.asdict(gains_obj),
        "model_params": dataclasses.asdict(params),
        "q0": None,
        "q0_chained": None if q0_chained is None else np.asarray(q0_chained, dtype=float).tolist(),
        "options": dataclasses.asdict(opt),
        "physics": None if physics is None else to_record(physics),
        "seed": None if physics is None else physics.seed,
        "state_names": list(model.state_names),
        "input_names": list(model.input_names),
    }
    return Run(config, result, recorder, reference)


def physics_options(vehicle: str, groups: Mapping[str, Mapping[str, Any]], *, friction=None, noise_std=None):
    """:class:`~nh_mujoco.physics.runner.PhysicsOptions` from sorted ``--set`` groups (values coerced)."""
    from nh_mujoco.kinematics.base import coerce_like
    from nh_mujoco.physics.runner import PhysicsOptions
    from nh_mujoco.servo import ServoLimits
    servo = make_params(ServoLimits, groups.get("servo", {}), owner="servo layer")
    base = PhysicsOptions()
    scalars = {k: coerce_like(getattr(base, k), v, name=k, owner="physics")
               for k, v in groups.get("physics", {}).items()}
    mjcf = {}
    for k, v in groups.get("mjcf", {}).items():
        # load_spec coerces and validates each MJCF knob (numbers, or pairs such as solref=0.02,1)
        if isinstance(v, str):
            try:
                items = [float(x) for x in v.split(",")]
            except ValueError:
                raise errors.BadParameterError(
                    f"parameter {k!r} of the {vehicle} model must be a number or comma-separated numbers, "
                    f"got {v!r}") from None
            v = items[0] if len(items) == 1 else items
        mjcf[k] = v
    if friction is not None:
        friction = coerce_like(1.0, friction, name="friction", owner="physics")
    true_lengths = {k[len(TRUE_PREFIX):]: coerce_like(1.0, v, name=k, owner="physics")
                    for k, v in groups.get("true_model", {}).items()}
    phy = dataclasses.replace(base, servo=servo, model_overrides=mjcf, friction=friction,
                              noise_std=dict(noise_std or {}), true_lengths=true_lengths, **scalars)
    phy.validate(get_model(vehicle).state_names)
    return phy


def to_record(obj: Any) -> Any:
    """A dataclass (nested, with mapping fields) as plain dicts for run.json."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_record(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): to_record(v) for k, v in obj.items()}
    return obj


def catalogue() -> dict[str, Any]:
    """What ``nh-mujoco list`` prints: vehicles/plants and controllers with their parameters."""
    from nh_mujoco.kinematics import MODELS
    from nh_mujoco.kinematics.chained import CHAINED
    vehicles = {}
    for name, m in MODELS.items():
        vehicles[name] = {"title": m.title, "kind": "vehicle" if m.vehicle else "plant",
                          "states": list(m.state_names), "inputs": list(m.input_names),
                          "parameters": dataclasses.asdict(m.params_cls()),
                          "chained_form": name in CHAINED}
    ctrls = {}
    for name, per in sorted(controllers.REGISTRY.items()):
        if name.startswith("_"):
            continue
        ctrls[name] = {veh: {"title": cls.title, "smooth": cls.smooth,
                             "parameters": dataclasses.asdict(cls.Gains())}
                       for veh, cls in sorted(per.items())}
    return {"vehicles": vehicles, "controllers": ctrls}
