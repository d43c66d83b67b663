"""Run keys in a study: the package's run-key table (:mod:`nh_mujoco.runs.keys`) as a study reads it,
value normalisation, and the :class:`~nh_mujoco.runs.RunConfig` of one study run.

    from nh_mujoco.studies import keys
    ns = keys.namespace("car", "homogeneous_tv")
    keys.normalize(ns, "friction", 1, "[grid]")      # -> 1.0
    keys.run_config(config)                          # the RunConfig of a study run (backend mujoco)

A study run's *config* is ``{"vehicle", "controller", "q0", "q0_chained", "params"}`` (``params``: the
run keys the study sets, normalised; a case on a robot binding also has ``robot``, the pinned binding);
its RunConfig resolves every other key to the package default, and its run-id is that RunConfig's
(:meth:`~nh_mujoco.runs.RunConfig.run_id`).  A study may set every run key of the vehicle and law
except those of :data:`REFUSED`.  Building a RunConfig checks every value as ``--set`` does;
:func:`check_run` also compiles the MJCF once per distinct model setting (cached).
"""

from __future__ import annotations

import dataclasses
import functools
import json
from collections.abc import Mapping
from typing import Any

from nh_mujoco import errors
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.base import coerce_like
from nh_mujoco.runs import RunConfig, RunKey, run_keys
from nh_mujoco.runs.config import check_length
from nh_mujoco.studies.canon import canonical_json, finite, is_number

REFUSED = {
    "mode": "MuJoCo runs are sampled-data only (mode is fixed)",
    "engine": "the sweep executor chooses the MuJoCo engine (results do not depend on it)",
    "threads": "the sweep executor sets the Batch threads (results do not depend on them)",
    "backend": "a sweep runs MuJoCo (backend mujoco) and its ideal sampled reference",
}
IDENTITY_KEYS = ("vehicle", "controller")
IC_KEYS = ("q0", "q0_chained")
BATCH_THREADS = 1
"""``mujoco.batch`` threads per worker (a Dask worker runs one task per core)."""


@dataclasses.dataclass(frozen=True)
class Namespace:
    """The run keys of ``controller`` on ``vehicle`` a study may set (the MuJoCo backend's)."""

    vehicle: str
    controller: str
    keys: Mapping[str, RunKey]

    def allowed(self) -> list[str]:
        return sorted(set(IDENTITY_KEYS) | set(IC_KEYS) | {k for k in self.keys if k not in REFUSED})

    def lookup(self, key: str, where: str) -> RunKey:
        if key in REFUSED:
            raise errors.UnknownNameError(f"{where}: key {key!r} cannot be set in a study: {REFUSED[key]}")
        if key not in self.keys:
            raise errors.unknown_name(f"run key in {where} (for {self.controller} on {self.vehicle})", key,
                                      self.allowed())
        return self.keys[key]


@functools.cache
def namespace(vehicle: str, controller: str) -> Namespace:
    """:class:`Namespace` of ``controller`` on ``vehicle`` (UnknownNameError for unknown names)."""
    from nh_mujoco.physics import LAYOUTS
    get_model(vehicle)
    if vehicle not in LAYOUTS:
        raise errors.UnknownNameError(f"vehicle {vehicle!r} has no MuJoCo model; a sweep needs one of: "
                                      f"{', '.join(sorted(LAYOUTS))}")
    return Namespace(vehicle, controller, run_keys(vehicle, controller, "mujoco"))


def normalize(ns: Namespace, key: str, value: Any, where: str) -> Any:
    """``value`` of run key ``key`` as the canonical JSON type of its default, or a typed error."""
    default = ns.lookup(key, where).default
    what = f"{where}: {key}"
    if ns.keys[key].part == "mjcf":
        if is_number(value):
            return finite(float(value), what)
        if isinstance(value, list) and value and all(is_number(v) for v in value):
            return [finite(float(v), what) for v in value]
        raise errors.BadParameterError(f"{what} must be a number or a list of numbers, got {value!r}")
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise errors.BadParameterError(f"{what} must be true or false, got {value!r}")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise errors.BadParameterError(f"{what} must be a string, got {value!r}")
        return value
    if isinstance(default, tuple):
        if not (isinstance(value, list) and all(is_number(v) for v in value)):
            raise errors.BadParameterError(f"{what} must be a list of numbers, got {value!r}")
        return list(coerce_like(default, value, name=key, owner=where))
    if isinstance(default, (int, float)):
        if not is_number(value):
            raise errors.BadParameterError(f"{what} must be a number, got {value!r}")
        return coerce_like(default, value, name=key, owner=where)
    raise errors.BadParameterError(f"{what}: values of this key cannot be set in a study")   # pragma: no cover


# --- the RunConfig of a study run -----------------------------------------------------------------------


def run_config(config: Mapping[str, Any], *, q0: Any = None, q0_chained: Any = None) -> RunConfig:
    """The MuJoCo RunConfig of study run ``config`` (executed with :data:`BATCH_THREADS` threads, which
    no result depends on); ``q0`` / ``q0_chained``: a batch of initial states instead of the run's."""
    if q0 is None and q0_chained is None:
        return _run_config(canonical_json(dict(config)))
    return _build(config, q0, q0_chained)


@functools.lru_cache(maxsize=4096)
def _run_config(key: str) -> RunConfig:
    config = json.loads(key)
    return _build(config, config["q0"], config["q0_chained"])


def _build(config: Mapping[str, Any], q0: Any, q0_chained: Any) -> RunConfig:
    settings = {**config["params"], "threads": BATCH_THREADS}
    robot = config.get("robot")       # a pinned robot binding (docs/robots.md), or None: the shipped model
    if q0_chained is not None:
        return RunConfig.build(config["vehicle"], config["controller"], q0_chained=q0_chained, backend="mujoco",
                               settings=settings, robot=robot)
    return RunConfig.build(config["vehicle"], config["controller"], q0=q0, backend="mujoco", settings=settings,
                           robot=robot)


def check_run(config: Mapping[str, Any]) -> None:
    """Typed error unless every value of ``config`` is valid for its run (as ``--set``) and its MJCF
    compiles; the initial state's realisability and singular sets are checked by the run itself."""
    cfg = run_config(config)
    check_length(cfg)       # a study has no --allow-long: a run of more periods is refused
    phy = cfg.physics
    if phy.robot is not None:
        return              # its model compiled (and was checked) when the binding was loaded
    _check_model(cfg.vehicle, canonical_json({"mjcf": dict(phy.model_overrides), "friction": phy.friction,
                                              "model": dataclasses.asdict(cfg.model_params),
                                              "timestep": phy.timestep, "integrator": phy.integrator,
                                              "true_lengths": dict(phy.true_lengths)}))


@functools.lru_cache(maxsize=1024)
def _check_model(vehicle: str, key: str) -> None:
    """The MJCF of these parameters compiles (and its contact time constant suits the timestep)."""
    from nh_mujoco.physics.runner import PhysicsOptions, build_model
    k = json.loads(key)
    phy = dataclasses.replace(PhysicsOptions(), model_overrides=k["mjcf"], friction=k["friction"],
                              timestep=k["timestep"], integrator=k["integrator"], true_lengths=k["true_lengths"])
    build_model(vehicle, phy, get_model(vehicle).params(**k["model"]))


def physical_q0(config: Mapping[str, Any]) -> list[float]:
    """The run's initial state in physical coordinates (``q0_chained`` converted with the run's lengths)."""
    return [float(v) for v in run_config(config).q0[0]]
