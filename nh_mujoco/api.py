"""The façade: the Python API behind ``nh-mujoco``: names (or a RunConfig) in, a finished run out.

    >>> import nh_mujoco
    >>> run = nh_mujoco.simulate("unicycle", "aicardi", q0=[1.0, 1.0, 0.5], t_final=20, dt=0.01)
    >>> run.status, run.metrics["final_error_norm"]
    >>> run.save("out/aicardi")          # trajectory.csv, run.json, plot.png
    >>> again = nh_mujoco.simulate(nh_mujoco.load_config("out/aicardi").replace(gamma=2.0))

``q0`` may be one state (n,) or a batch (N, n): a batch runs vectorised and
``run.result.run(i)`` gives each run.  ``q0_chained`` takes chained coordinates
instead (as the thesis's chapter 6 gives its initial conditions).
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from nh_mujoco import controllers, errors
from nh_mujoco.runs import READABLE_FORMATS, RUN_FORMAT, Run, RunConfig, run_keys, versions
from nh_mujoco.runs import simulate as simulate_config
from nh_mujoco.runs.config import check_length

__all__ = ["RUN_FORMAT", "Run", "RunConfig", "catalogue", "load_config", "simulate", "versions"]


def simulate(vehicle: str | RunConfig | None, controller: str | type | controllers.Controller | None = None,
             q0: Any = None, *,
             q0_chained: Any = None, overrides: Mapping[str, Any] | None = None, gains: Mapping[str, Any] | None = None,
             model_params: Mapping[str, Any] | None = None, backend: str | None = None,
             friction: float | None = None, noise_std: Mapping[str, float] | None = None,
             record_states: float | None = None, with_reference: bool = False, allow_long: bool = False,
             robot: Any = None, **options: Any) -> Run:
    """Run ``controller`` on ``vehicle`` from ``q0`` (physical order) or ``q0_chained``; or run a
    :class:`~nh_mujoco.runs.RunConfig` given as the only argument.

    ``controller``: a registry name, ``PATH.py:Class``, ``package.module:Class``, a class, or a
    :class:`~nh_mujoco.Controller` *object* (its own gains and model parameters; each run a copy of
    it): the last runs in this process only, and its run.json says ``"replayable": false`` with the
    reason (``nh-mujoco run --config`` refuses it).

    ``backend``: ``"kinematic"`` (the ideal model, the default without a robot) or ``"mujoco"`` (the MJCF
    vehicle through the servo layer; ``friction`` sets the ground mu, ``noise_std`` seeded sensor noise per
    state).  ``robot``: a robot binding (TOML path or a loaded ``nh_mujoco.physics.robots.Robot``;
    docs/robots.md) to run on instead of the shipped model; ``vehicle`` may then be None (it is the
    binding's) and the backend defaults to ``"mujoco"``.
    ``overrides`` are run keys ``name=value`` (as ``--set``; ``nh-mujoco list`` prints them): controller
    gains, model parameters and, for MuJoCo, servo limits, MJCF parameters and physics options;
    ``gains`` / ``model_params`` give the first two explicitly.  Remaining keyword arguments are
    :class:`~nh_mujoco.ideal.SimOptions` fields.

    ``record_states``: for the MuJoCo backend, record the full MuJoCo state at this rate [Hz] or
    faster (``run.states(i)``, saved as ``states.npz``: what ``nh-mujoco render`` replays).
    ``with_reference``: for the MuJoCo backend, also run the ideal kinematic loop of the same law,
    gains and q0 (``run.reference``, saved as ``trajectory_ideal.csv``: the ghost of a video).
    ``allow_long``: run more than :data:`~nh_mujoco.runs.config.LONG_RUN_PERIODS` control periods
    (``t_final / dt``; refused otherwise, see ``nh-mujoco run --allow-long``).
    """
    if isinstance(vehicle, RunConfig):
        if controller is not None or q0 is not None or q0_chained is not None or overrides or options:
            raise errors.BadParameterError("simulate(config) takes the RunConfig alone; change it with "
                                           "config.replace(name=value)")
        check_length(vehicle, allow_long)
        return simulate_config(vehicle)
    if controller is None:
        raise errors.BadParameterError("simulate needs a vehicle and a controller (or a RunConfig)")
    if backend is None:
        backend = "kinematic" if robot is None else "mujoco"
    config = RunConfig.build(vehicle, controller, q0=q0, q0_chained=q0_chained, backend=backend,
                             settings=overrides, gains=gains, model_params=model_params, friction=friction,
                             noise_std=noise_std, record_states=record_states, with_reference=with_reference,
                             robot=robot, **options)
    check_length(config, allow_long)
    return simulate_config(config)


def load_config(source: str | Path, *, run_id: str | None = None, backend: str | None = None) -> RunConfig:
    """The :class:`~nh_mujoco.runs.RunConfig` recorded in ``source``: a run's ``run.json`` (or its
    directory), a comparison's ``comparison.json`` (its MuJoCo run), or a sweep's results directory
    with ``run_id`` (that row's resolved config).  ``backend``: the backend the caller needs."""
    from nh_mujoco.runs.files import check_path_name
    path = check_path_name(source, "recorded run")
    if path.is_dir() and not (path / "run.json").is_file() and not (path / "comparison.json").is_file():
        if run_id is None:
            raise errors.BadParameterError(f"{path} is not a run or comparison directory; for a sweep's results "
                                           f"directory give --run-id ID")
        from nh_mujoco.studies.store import row_config
        config = RunConfig.from_record(row_config(path, run_id))
    else:
        if run_id is not None:
            raise errors.BadParameterError(f"--run-id selects a row of a sweep's results directory; {path} is a "
                                           f"recorded run")
        config = RunConfig.from_record(_recorded_config(path))
    if backend is not None and config.backend != backend:
        raise errors.BadParameterError(f"{path} records a {config.backend} run; this command needs a {backend} run")
    return config


def _recorded_config(path: Path) -> dict[str, Any]:
    if path.is_dir():
        path = path / ("run.json" if (path / "run.json").is_file() else "comparison.json")
    try:
        rec = json.loads(path.read_text())
    except FileNotFoundError:
        raise errors.BadParameterError(f"no recorded run at {path}") from None
    except (OSError, ValueError) as exc:
        raise errors.BadParameterError(f"cannot read the recorded run {path}: {exc}") from None
    if not isinstance(rec, dict) or rec.get("format") not in READABLE_FORMATS:
        raise errors.BadParameterError(f"{path} is not a run.json or comparison.json of nh_mujoco (format "
                                       f"{rec.get('format') if isinstance(rec, dict) else None!r}; readable: "
                                       f"{', '.join(map(str, READABLE_FORMATS))})")
    cfg = rec.get("config", {})
    if "runs" in cfg:       # a comparison: replay its MuJoCo run
        return dict(cfg["runs"]["physics"]["config"])
    return dict(cfg)


def catalogue() -> dict[str, Any]:
    """What ``nh-mujoco list`` prints: vehicles/plants and controllers with their parameters, and the
    run keys of the options, the MuJoCo physics, servo layer and MJCF of each vehicle (with defaults,
    units and one-line docs; :mod:`nh_mujoco.runs.keys`)."""
    from nh_mujoco.kinematics import MODELS
    from nh_mujoco.kinematics.chained import CHAINED
    from nh_mujoco.physics import LAYOUTS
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
    keys = {}
    for vehicle in LAYOUTS:
        law = next(law for law, per in sorted(controllers.REGISTRY.items()) if vehicle in per)
        keys[vehicle] = [k.record() for k in run_keys(vehicle, law, "mujoco").values()
                         if k.part not in ("gains", "model")]
    return {"vehicles": vehicles, "controllers": ctrls, "installed_controllers": _installed_laws(),
            "run_keys": keys}


def _installed_laws() -> dict[str, dict[str, Any]]:
    """The laws installed packages register (entry points): {name: {source, vehicle | error}}."""
    from nh_mujoco.controllers import loading
    out: dict[str, dict[str, Any]] = {}
    for name, source in sorted(loading.entry_points().items()):
        try:
            out[name] = {"source": source, "vehicle": loading.law_class(source).vehicle}
        except errors.NhMujocoError as exc:
            out[name] = {"source": source, "error": str(exc)}
    return out
