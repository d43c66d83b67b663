"""Run keys: the key namespace of one (vehicle, law), value normalisation, and the routing and checks of
one run config.

    from nh_mujoco.studies import keys
    ns = keys.namespace("car", "homogeneous_tv")
    keys.normalize(ns, "friction", 1, "[grid]")      # -> 1.0
    keys.route(config)                               # keyword arguments of nh_mujoco.api.simulate

A run key is routed by :func:`nh_mujoco.api.split_overrides` exactly as ``--set`` (see
:mod:`nh_mujoco.studies.spec` for the list).  The checks build the gains, servo limits, physics options
and the MJCF once per distinct setting (cached).
"""

from __future__ import annotations

import dataclasses
import functools
import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from nh_mujoco import api, errors
from nh_mujoco.controllers.base import controller_class
from nh_mujoco.ideal import SimOptions
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.base import coerce_like, make_params
from nh_mujoco.kinematics.chained import CHAINED
from nh_mujoco.studies.canon import canonical_json, finite, is_number

SIM_KEYS = tuple(f.name for f in dataclasses.fields(SimOptions) if f.name != "mode")
"""SimOptions fields a study may set (``mode`` is fixed: the MuJoCo runner is sampled-data)."""
PHYSICS_KEYS = ("timestep", "integrator", "latency", "seed", "settle_time")
"""PhysicsOptions scalars a study may set."""
REFUSED = {
    "mode": "MuJoCo runs are sampled-data only (mode is fixed)",
    "engine": "the sweep executor chooses the MuJoCo engine (results do not depend on it)",
    "threads": "the sweep executor sets the Batch threads (results do not depend on them)",
    "backend": "a sweep runs MuJoCo (backend mujoco) and its ideal sampled reference",
}
IDENTITY_KEYS = ("vehicle", "controller")
IC_KEYS = ("q0", "q0_chained")

# --- the key namespace of one (vehicle, law) -----------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Namespace:
    """The run keys of ``controller`` on ``vehicle``: group -> {key: default} (``mjcf`` defaults None)."""

    vehicle: str
    controller: str
    groups: Mapping[str, Mapping[str, Any]]

    def allowed(self) -> list[str]:
        return sorted(set(IDENTITY_KEYS) | set(IC_KEYS) | {k for g in self.groups.values() for k in g})

    def lookup(self, key: str, where: str) -> tuple[str, Any]:
        if key in REFUSED:
            raise errors.UnknownNameError(f"{where}: key {key!r} cannot be set in a study: {REFUSED[key]}")
        for group, names in self.groups.items():
            if key in names:
                return group, names[key]
        raise errors.unknown_name(f"run key in {where} (for {self.controller} on {self.vehicle})", key,
                                  self.allowed())


@functools.cache
def namespace(vehicle: str, controller: str) -> Namespace:
    """:class:`Namespace` of ``controller`` on ``vehicle`` (UnknownNameError for unknown names)."""
    from nh_mujoco.physics import LAYOUTS, parameter_names
    from nh_mujoco.physics.runner import PhysicsOptions
    from nh_mujoco.servo import ServoLimits
    model = get_model(vehicle)
    if vehicle not in LAYOUTS:
        raise errors.UnknownNameError(f"vehicle {vehicle!r} has no MuJoCo model; a sweep needs one of: "
                                      f"{', '.join(sorted(LAYOUTS))}")
    cls = controller_class(controller, vehicle)
    model_names = {f.name for f in dataclasses.fields(model.params_cls)}
    groups: dict[str, dict[str, Any]] = {
        "option": {k: getattr(SimOptions(), k) for k in SIM_KEYS},
        "friction": {"friction": 1.0},
        "noise": {f"noise.{s}": 0.0 for s in model.state_names},
        "gain": {f.name: getattr(cls.Gains(), f.name) for f in dataclasses.fields(cls.Gains)},
        "model": {f.name: getattr(model.params_cls(), f.name) for f in dataclasses.fields(model.params_cls)},
        "servo": {f.name: getattr(ServoLimits(), f.name) for f in dataclasses.fields(ServoLimits)},
        "mjcf": {k: None for k in parameter_names(vehicle) if k not in model_names and k != "friction"},
        "physics": {k: getattr(PhysicsOptions(), k) for k in PHYSICS_KEYS},
        # a model-parameter error: the MJCF's true length differs from the law's (api.TRUE_PREFIX)
        "true_model": {api.TRUE_PREFIX + f.name: getattr(model.params_cls(), f.name)
                       for f in dataclasses.fields(model.params_cls)},
    }
    seen: dict[str, str] = {}
    for group, names in groups.items():
        for key in names:
            if key in seen or key in IDENTITY_KEYS or key in IC_KEYS:
                raise errors.UnknownNameError(f"run key {key!r} of {controller} on {vehicle} is ambiguous "
                                              f"({seen.get(key, 'run identity')} and {group}); "
                                              f"this is a bug of nh_mujoco")
            seen[key] = group
    return Namespace(vehicle, controller, groups)


def normalize(ns: Namespace, key: str, value: Any, where: str) -> Any:
    """``value`` of run key ``key`` as the canonical JSON type of its default, or a typed error."""
    group, default = ns.lookup(key, where)
    what = f"{where}: {key}"
    if group == "mjcf":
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


# --- routing and checks of one run config ----------------------------------------------------------------


def route(config: Mapping[str, Any]) -> dict[str, Any]:
    """Keyword arguments of :func:`nh_mujoco.api.simulate` for the MuJoCo run of ``config``:
    ``{"vehicle", "controller", "q0", "q0_chained", "friction", "noise_std", "options", "overrides",
    "groups"}`` (``groups``: :func:`~nh_mujoco.api.split_overrides` of the overrides)."""
    params = dict(config["params"])
    friction = params.pop("friction", None)
    noise = {k.split(".", 1)[1]: params.pop(k) for k in list(params) if k.startswith("noise.")}
    options = {k: params.pop(k) for k in SIM_KEYS if k in params}
    groups = api.split_overrides(config["controller"], config["vehicle"], params, backend="mujoco")
    return {"vehicle": config["vehicle"], "controller": config["controller"], "q0": config["q0"],
            "q0_chained": config["q0_chained"], "friction": friction, "noise_std": noise, "options": options,
            "overrides": params, "groups": groups}


def check_run(config: Mapping[str, Any]) -> None:
    """Typed error unless every value of ``config`` is valid for its run (everything
    :func:`nh_mujoco.api.simulate` checks before stepping, and the MJCF compiles); the initial state is
    checked by the run itself."""
    key = canonical_json({k: v for k, v in config.items() if k not in IC_KEYS})
    _check_cached(key)


@functools.lru_cache(maxsize=4096)
def _check_cached(key: str) -> None:
    from nh_mujoco.physics.runner import steps_per_period
    cfg = json.loads(key)
    cfg.update({"q0": None, "q0_chained": None})
    r = route(cfg)
    cls = controller_class(r["controller"], r["vehicle"])
    g, mp = r["groups"]["gains"], r["groups"]["model"]
    gains = make_params(cls.Gains, g, owner=f"controller {r['controller']} on {r['vehicle']}")
    params = get_model(r["vehicle"]).params(**mp)
    cls(gains=gains, model_params=params)
    opt = SimOptions.from_kwargs(**r["options"])
    opt.validate()
    phy = api.physics_options(r["vehicle"], r["groups"], friction=r["friction"], noise_std=r["noise_std"])
    steps_per_period(opt.dt, phy.timestep)
    _check_model(r["vehicle"], canonical_json({"mjcf": r["groups"]["mjcf"], "friction": r["friction"],
                                               "model": mp, "timestep": phy.timestep,
                                               "integrator": phy.integrator,
                                               "true_lengths": dict(phy.true_lengths)}))


@functools.lru_cache(maxsize=1024)
def _check_model(vehicle: str, key: str) -> None:
    """The MJCF of these parameters compiles (and its contact time constant suits the timestep)."""
    import dataclasses as dc

    from nh_mujoco.physics.runner import PhysicsOptions, build_model
    k = json.loads(key)
    phy = dc.replace(PhysicsOptions(), model_overrides=k["mjcf"], friction=k["friction"], timestep=k["timestep"],
                     integrator=k["integrator"], true_lengths=k.get("true_lengths", {}))
    build_model(vehicle, phy, get_model(vehicle).params(**k["model"]))


def physical_q0(config: Mapping[str, Any]) -> list[float]:
    """The run's initial state in physical coordinates (``q0_chained`` converted with the run's lengths)."""
    if config["q0"] is not None:
        return [float(v) for v in config["q0"]]
    r = route(config)
    params = get_model(config["vehicle"]).params(**r["groups"]["model"])
    xc = np.asarray([config["q0_chained"]], dtype=float)
    return [float(v) for v in CHAINED[config["vehicle"]].from_chained(xc, params)[0]]
