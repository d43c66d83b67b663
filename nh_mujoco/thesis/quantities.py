"""What a figure plots, computed from a recorded run: states, chained coordinates and inputs, sigma, z.

Quantities the simulator does not record are computed from the recorded trajectory with the
controller's own functions: the sliding variable ``sigma = x2 + c x1`` (3.44)
(``Example31Law.sigma``), the chained coordinates (``ChainedForm.to_chained``) and chained inputs
(``ChainedForm.inputs_to_chained`` of the commanded inputs), and the adaptive estimate ``theta_hat``
of the backstepping laws, obtained by replaying the controller over the recorded states
(:func:`replay_internal_states`; the replayed commands are checked bit-identical to the recorded
ones, so the replay is the run's own controller state).
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.aismc import AismcController
from nh_mujoco.controllers.base import Controller, controller_class
from nh_mujoco.controllers.ch3 import Example31Law, backstep310_to_z
from nh_mujoco.controllers.ch4 import AdaptiveBackstepping
from nh_mujoco.ideal import RunResult
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.base import Model
from nh_mujoco.kinematics.chained import get_chained
from nh_mujoco.thesis.catalogue import DT, QUANTITIES, Figure
from nh_mujoco.thesis.runs import CaseResult, Side


@dataclasses.dataclass
class Series:
    """One curve of a figure: its legend label and values against time."""

    label: str
    t: np.ndarray
    y: np.ndarray
    step: bool = False          # inputs: drawn as zero-order hold


Quantity = tuple[list[Series], str, list[str]]
"""``(series, y-axis label, notes)`` of one quantity of a run."""

CHAINED_LABELS = {
    "unicycle": ("x1 = θ [rad]", "x2 = x cosθ + y sinθ [m]", "x3 = x sinθ − y cosθ [m]"),
    "car": ("x1 = x [m]", "x2 = tanφ / (l cos³θ) [1/m]", "x3 = tanθ [-]", "x4 = y [m]"),
    "car_trailer": ("x1 [m]", "x2 [1/m²]", "x3 [1/m]", "x4 = tanθ1 [-]", "x5 [m]"),
    "firetruck": ("x1 = x [m]", "x2 = tanφ0 / (l0 cos³θ0) [1/m]", "x3 = tanθ0 [-]", "x4 = y [m]",
                  "x5 of (6.36) [1/m]", "x6 = θ1 [rad]"),
}
CHAINED_INPUT_LABELS = {
    "unicycle": ("v1 = ω [rad/s]", "v2 = v − x3 ω [m/s]"),
    "car": ("v1 = cosθ · v [m/s]", "v2 [1/(m s)]"),
    "car_trailer": ("v1 [m/s]", "v2 [1/(m² s)]"),
    "firetruck": ("v1 = cosθ0 · v [m/s]", "v2 [1/(m s)]", "v3 [1/(m s)]"),
}
PLANT_UNIT = "[-]"
"""The thesis gives no units for the chapter 3/4 plants."""


def side_name(side: Side) -> str:
    """"MuJoCo" or "ideal"."""
    return "MuJoCo" if side.backend == "mujoco" else "ideal"


def recorded(side: Side) -> RunResult:
    """The run of a side that has one."""
    if side.run is None:
        raise ValueError(f"the {side_name(side)} side has no run: {side.refused}")
    return side.run


def _internal_state(ctrl: Controller) -> np.ndarray:
    if ctrl.xi is None:
        raise RuntimeError(f"{type(ctrl).__name__} has no internal state: it was not reset")
    return ctrl.xi


def replay_internal_states(side: Side, law: str, vehicle: str, overrides: dict[str, object]) -> np.ndarray:
    """The controller's internal state ``xi`` at every recorded row, by stepping a fresh controller of
    the same law and gains over the recorded states (what the closed loop did, row by row).

    Raises RuntimeError if a replayed command differs from the recorded one by a single bit (the
    replay would then not be the run's controller)."""
    if side.xi is not None:
        return side.xi
    r = recorded(side)
    ctrl = make_controller(law, vehicle, gains=overrides)
    ctrl.reset(r.q[:1], r.t[1] - r.t[0] if len(r.t) > 1 else DT)
    xi = np.empty((len(r.t), _internal_state(ctrl).shape[1]))
    for k in range(len(r.t) - 1):
        xi[k] = _internal_state(ctrl)[0]
        with np.errstate(all="ignore"):
            u = ctrl.step(float(r.t[k]), r.q[k:k + 1])
        if not np.array_equal(u[0], r.u[k], equal_nan=True):
            raise RuntimeError(f"replay of {law} on {vehicle} differs from the run at t={r.t[k]:g}: "
                               f"{u[0].tolist()} vs {r.u[k].tolist()}")
    xi[-1] = _internal_state(ctrl)[0]
    side.xi = xi
    return xi


def axis_label(name: str) -> str:
    """A physical state or input with its unit (matplotlib is imported on first use)."""
    from nh_mujoco.runs.plotting import axis_label as label_with_unit
    return label_with_unit(name)


def _label(model: Model, name: str) -> str:
    return axis_label(name) if model.vehicle else f"{name} {PLANT_UNIT}"


def _commands(r: RunResult) -> tuple[int, np.ndarray]:
    """``(k, t[:k])``: the rows whose command was held (the last row repeats the last command)."""
    k = max(len(r.t) - 1, 1)
    return k, r.t[:k]


def _states(case: CaseResult, side: Side) -> Quantity:
    r, model = recorded(side), get_model(case.vehicle)
    order = getattr(controller_class(case.law, case.vehicle), "thesis_states", ()) or model.state_names
    if tuple(order) != tuple(model.state_names):
        out = [Series(f"x{i + 1} = {_label(model, nm)}", r.t, model.get(r.q, nm)) for i, nm in enumerate(order)]
        return out, "states (the thesis's x1, x2, ...)", []
    return [Series(_label(model, nm), r.t, model.get(r.q, nm)) for nm in model.state_names], "states", []


def _chained(case: CaseResult, side: Side) -> Quantity:
    r, model, notes = recorded(side), get_model(case.vehicle), []
    form = get_chained(case.vehicle)
    params = model.params()
    with np.errstate(all="ignore"):
        x = form.to_chained(r.q, params)
    outside = form.singular.inside(r.q, params)
    if np.any(outside):
        x = np.where(outside[:, None], np.nan, x)
        notes.append(f"{side_name(side)}: the state leaves the chained-form domain at t = "
                     f"{r.t[np.argmax(outside)]:.3g} s ({form.singular.description}); not drawn there")
    labels = CHAINED_LABELS[case.vehicle]
    return [Series(labels[i], r.t, x[:, i]) for i in range(form.n)], "chained coordinates", notes


def _chained_inputs(case: CaseResult, side: Side) -> Quantity:
    r, model = recorded(side), get_model(case.vehicle)
    form = get_chained(case.vehicle)
    k, tt = _commands(r)
    with np.errstate(all="ignore"):
        v = form.inputs_to_chained(r.q[:k], r.u[:k], model.params())
    labels = CHAINED_INPUT_LABELS[case.vehicle]
    return [Series(labels[i], tt, v[:, i], step=True) for i in range(v.shape[1])], "chained inputs", []


def _inputs(case: CaseResult, side: Side) -> Quantity:
    r, model = recorded(side), get_model(case.vehicle)
    k, tt = _commands(r)
    return [Series(_label(model, nm), tt, r.u[:k, model.input_index(nm)], step=True)
            for nm in model.input_names], "control input", []


def _aismc_v(case: CaseResult, side: Side) -> Quantity:
    r, model = recorded(side), get_model(case.vehicle)
    cls = controller_class(case.law, case.vehicle)
    if not issubclass(cls, AismcController):
        raise errors.UnknownNameError(f"quantity 'aismc_v' needs an AISMC law, not {case.law!r}")
    k, tt = _commands(r)
    nm = cls.steer_input
    return [Series(f"v = {axis_label(nm)}", tt, r.u[:k, model.input_index(nm)], step=True)], "chain input v", []


def _sigma(case: CaseResult, side: Side) -> Quantity:
    ctrl = make_controller(case.law, case.vehicle, gains=case.overrides)
    if not isinstance(ctrl, Example31Law):
        raise errors.UnknownNameError(f"quantity 'sigma' needs a law of Example 3.1, not {case.law!r}")
    r = recorded(side)
    return [Series(f"σ = x2 + c x1 {PLANT_UNIT}", r.t, ctrl.sigma(r.q))], "sliding variable (3.44)", []


def _z_backstep(case: CaseResult, side: Side) -> Quantity:
    r, model = recorded(side), get_model(case.vehicle)
    xi = replay_internal_states(side, case.law, case.vehicle, case.overrides)
    theta = model.params().theta
    z = backstep310_to_z(r.q, xi[:, 0], theta)
    names = ("x1", "z1 = x2 + x1", "z2 = x3 + 2 z1 + θ̂", f"θ̃ = θ − θ̂ (θ = {theta:g})")
    out = [Series(f"{nm} {PLANT_UNIT}", r.t, z[:, i]) for i, nm in enumerate(names)]
    out.append(Series(f"θ̂ {PLANT_UNIT}", r.t, xi[:, 0]))
    notes = ["z1, z2, θ̂ from the recorded states and the controller's θ̂, replayed (bit-identical commands)"]
    return out, "(x1, z1, z2, θ̃) of (3.22), and θ̂", notes


def _z_rigid(case: CaseResult, side: Side) -> Quantity:
    r, model = recorded(side), get_model(case.vehicle)
    xi = replay_internal_states(side, case.law, case.vehicle, case.overrides)
    ctrl = make_controller(case.law, case.vehicle, gains=case.overrides)
    if not isinstance(ctrl, AdaptiveBackstepping):
        raise errors.UnknownNameError(f"quantity 'z_rigid' needs the rigid body's law, not {case.law!r}")
    z = ctrl.z(r.q, xi)
    theta = model.params().theta
    names = ("x1", "z1 = x1 + x2", "z2 = x3 + 2 z1 + v − θ̂")
    out = [Series(f"{nm} {PLANT_UNIT}", r.t, z[:, i]) for i, nm in enumerate(names)]
    out.append(Series(f"θ̃ = θ − θ̂ (θ = {theta:g}) {PLANT_UNIT}", r.t, theta - xi[:, 1]))
    notes = ["z from the recorded states and the controller's (v, θ̂), replayed (bit-identical commands); "
             "the controller's z2 carries v − θ̂ for θ̂ φ(x1) (4.25)"]
    return out, "(x1, z1, z2, θ̃) of (4.29)", notes


_QUANTITY: dict[str, Callable[[CaseResult, Side], Quantity]] = {
    "states": _states, "chained": _chained, "sigma": _sigma, "u": _inputs, "aismc_v": _aismc_v,
    "chained_inputs": _chained_inputs, "z_backstep": _z_backstep, "z_rigid": _z_rigid,
}
assert tuple(_QUANTITY) == QUANTITIES


def quantity_series(fig: Figure, case: CaseResult, side: Side, quantity: str) -> Quantity:
    """``(series, y-axis label, notes)`` of one quantity of a run (``side``) of ``fig``'s case."""
    if quantity not in _QUANTITY:
        raise errors.UnknownNameError(f"unknown quantity {quantity!r}; allowed: {', '.join(QUANTITIES)}")
    return _QUANTITY[quantity](case, side)
