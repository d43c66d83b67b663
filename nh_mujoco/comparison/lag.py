"""First-order actuator lag of the servo layer, fitted per input from a MuJoCo step response.

The test (:func:`step_schedule`): the vehicle starts at rest at the origin on flat ground and is
driven open loop through the servo layer of the comparison (same limits, friction, MJCF parameters,
timestep; no noise, no latency; the model's nominal ground friction, so that slip at low friction stays
in stage ``mujoco`` instead of being absorbed into the lag): a speed step ``v = 0.5 m/s`` at t = 0.1 s,
held; then, one input at a time, a rate pulse pair on each remaining input (``+a`` for 0.6 s, ``-a``
for 0.6 s, then 0: the steering angle goes to ``0.6 a`` and back; the unicycle's yaw rate
``+-1 rad/s``, the steering rates ``+-0.5 rad/s``).

For each input the *measured* kinematic input is the mean rate over each control period of the
quantity it drives, from the measured states: the rear-axle speed ``(dx cos th + dy sin th) / dt``
(``th`` the mid-period heading), the yaw rate ``d theta / dt``, the steering rates ``d phi / dt``.  The
model is the servo's applied command (``<input>_applied``, zero-order hold) through ``z' = (u - z) /
tau``, averaged over the same periods (exactly: ``u_k + (z_k - u_k) (tau / dt) (1 - exp(-dt / tau))``).
``tau`` minimises the RMS difference over the whole test; ``tau = 0`` (no lag) is a candidate, and
wins where the servo's lag compensation already cancels the lag (the wheels, see
``ServoLimits.lag_compensation``).

Fits are cached per (vehicle, kinematic parameters, physics options, dt) for the process.
"""

from __future__ import annotations

import dataclasses
import json
from typing import Any, Callable

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.signal import lfilter

from nh_mujoco import errors
from nh_mujoco.controllers.base import Controller
from nh_mujoco.ideal import SimOptions
from nh_mujoco.kinematics import Model, get_model

SPEED_STEP = 0.5
"""Speed step [m/s] of the lag test (a quarter of the default speed limit: no wheel slips)."""
RATE_STEP = {"omega": 1.0}
"""Rate pulse amplitude per input [rad/s]; other rate inputs: :data:`DEFAULT_RATE_STEP`."""
DEFAULT_RATE_STEP = 0.5
PULSE = 0.6
"""Duration [s] of each half of a rate pulse pair."""
TAU_MAX = 0.3
"""Largest lag [s] searched (ten times the slowest servo time constant, kv / kp = 33 ms)."""


@dataclasses.dataclass(frozen=True)
class InputFit:
    """The fit of one input: ``tau`` [s], RMS errors of the fitted lag and of no lag (``tau = 0``)
    [input units], the step amplitude, and the per-period signals (K,): applied command, measured
    mean rate, fitted model."""

    name: str
    tau: float
    rms: float
    rms_no_lag: float
    amplitude: float
    t: np.ndarray
    applied: np.ndarray
    measured: np.ndarray
    model: np.ndarray

    def record(self) -> dict[str, Any]:
        return {"tau": self.tau, "rms_error": self.rms, "rms_error_no_lag": self.rms_no_lag,
                "amplitude": self.amplitude, "rms_error_over_amplitude": self.rms / self.amplitude}


@dataclasses.dataclass(frozen=True)
class LagFit:
    """Fitted lags of one vehicle's servo layer: {input: :class:`InputFit`} and how it was measured."""

    vehicle: str
    dt: float
    inputs: dict[str, InputFit]
    status: str
    stop_reason: str
    t_final: float

    @property
    def tau(self) -> dict[str, float]:
        return {name: f.tau for name, f in self.inputs.items()}

    def record(self) -> dict[str, Any]:
        return {"method": "first-order lag per input fitted to a MuJoCo open-loop step response of the "
                          "servo layer (nh_mujoco.comparison.lag)",
                "dt": self.dt, "t_final": self.t_final, "status": self.status, "stop_reason": self.stop_reason,
                "speed_step": SPEED_STEP, "pulse": PULSE,
                "inputs": {name: f.record() for name, f in self.inputs.items()}}


def step_schedule(model: Model) -> tuple[Callable[[float], np.ndarray], float]:
    """The open-loop command ``u(t)`` (m,) of the lag test of ``model`` and its duration [s]."""
    iv = model.input_index("v")
    rates = [c for c in range(model.m) if c != iv]

    def u_of_t(t: float) -> np.ndarray:
        u = np.zeros(model.m)
        u[iv] = SPEED_STEP if t >= 0.1 - 1e-9 else 0.0
        for j, c in enumerate(rates):
            t0 = 1.0 + 2.0 * PULSE * j + 0.2 * j
            a = RATE_STEP.get(model.input_names[c], DEFAULT_RATE_STEP)
            if t0 - 1e-9 <= t < t0 + PULSE - 1e-9:
                u[c] = a
            elif t0 + PULSE - 1e-9 <= t < t0 + 2 * PULSE - 1e-9:
                u[c] = -a
        return u

    duration = 1.0 + (2.0 * PULSE + 0.2) * len(rates) + 0.4
    return u_of_t, duration


class OpenLoop(Controller):
    """A schedule ``u(t)`` (the same for every row), as a controller the runners accept; not registered."""

    name = "open_loop"
    title = "open-loop command schedule (lag test)"

    def __init__(self, vehicle: str, u_of_t: Callable[[float], np.ndarray]):
        self.vehicle = vehicle  # type: ignore[misc]  # one schedule class for every vehicle
        super().__init__()
        self.u_of_t = u_of_t

    def output(self, t: float, q: np.ndarray, xi: np.ndarray) -> np.ndarray:
        return np.tile(np.asarray(self.u_of_t(t), dtype=float), (len(q), 1))


def measured_rates(model: Model, q: np.ndarray, dt: float) -> dict[str, np.ndarray]:
    """Mean kinematic input over each control period (K,) from measured states ``q`` (K+1, n)."""
    heading = model.state_names[2]
    th = model.get(q, heading)
    dth = np.diff(th)
    mid = th[:-1] + 0.5 * dth
    out = {"v": (np.diff(model.get(q, "x")) * np.cos(mid) + np.diff(model.get(q, "y")) * np.sin(mid)) / dt}
    for name in model.input_names:
        if name == "omega":
            out[name] = dth / dt
        elif name.endswith("_rate"):
            out[name] = np.diff(model.get(q, name[: -len("_rate")])) / dt
    return out


def lagged_means(u: np.ndarray, tau: float, dt: float) -> np.ndarray:
    """Mean over each period of ``z' = (u - z) / tau`` (z(0) = 0) for a zero-order-hold ``u`` (K,)."""
    if tau <= 0:
        return np.asarray(u, dtype=float)
    a = np.exp(-dt / tau)
    z = np.asarray(lfilter([0.0, 1.0 - a], [1.0, -a], u))      # z at the start of each period
    return np.asarray(u + (z - u) * (tau / dt) * (1.0 - a), dtype=float)


def fit_tau(applied: np.ndarray, measured: np.ndarray, dt: float) -> tuple[float, float, float]:
    """``(tau, rms, rms_no_lag)``: the lag in [0, TAU_MAX] minimising the RMS of
    ``measured - lagged_means(applied, tau)``; a grid of 1 ms, refined by a bounded scalar search."""
    def rms(tau: float) -> float:
        return float(np.sqrt(np.mean((lagged_means(applied, tau, dt) - measured) ** 2)))

    grid = np.arange(0.0, TAU_MAX + 1e-12, 1e-3)
    errs = np.array([rms(tau) for tau in grid])
    i = int(np.argmin(errs))
    best_tau, best = float(grid[i]), float(errs[i])
    lo, hi = float(grid[max(i - 1, 0)]), float(grid[min(i + 1, len(grid) - 1)])
    if hi > lo:
        res = minimize_scalar(rms, bounds=(lo, hi), method="bounded", options={"xatol": 1e-8})
        if res.fun < best:
            best_tau, best = float(res.x), float(res.fun)
    return best_tau, best, float(errs[0])


_CACHE: dict[str, LagFit] = {}


def fit_lag(vehicle: str, model_params: Any = None, physics: Any = None, dt: float = 0.01) -> LagFit:
    """The fitted lag of ``vehicle``'s servo layer under ``physics`` (PhysicsOptions; noise, latency and a
    friction override are dropped: the lag models the actuators) at control period ``dt``; cached.

    Raises :class:`~nh_mujoco.errors.BadParameterError` if the test run stops early (diverged or
    singular): no lag can be fitted from it."""
    from nh_mujoco.physics.runner import PhysicsOptions, simulate_physics
    from nh_mujoco.runs import to_plain
    model = get_model(vehicle)
    params = model.params() if model_params is None else model_params
    phy = dataclasses.replace(PhysicsOptions() if physics is None else physics, noise_std={}, latency=0,
                              friction=None)
    key = json.dumps([vehicle, dataclasses.asdict(params), to_plain(phy), dt], sort_keys=True, default=str)
    if key in _CACHE:
        return _CACHE[key]
    u_of_t, duration = step_schedule(model)
    ctrl = OpenLoop(vehicle, u_of_t)
    ctrl.model_params = params
    t_final = round(duration / dt) * dt
    res = simulate_physics(ctrl, np.zeros(model.n), options=SimOptions(t_final=t_final, dt=dt), physics=phy)
    r = res.run(0)
    if r.status in ("diverged", "singular"):
        raise errors.BadParameterError(f"the lag test of the {vehicle} servo layer stopped "
                                       f"({r.status}: {r.stop_reason}); no lag can be fitted under these "
                                       f"physics options")
    meas = measured_rates(model, r.q, dt)
    inputs = {}
    for name in model.input_names:
        applied = r.extra[f"{name}_applied"][:-1]
        y = meas[name]
        tau, rms, rms0 = fit_tau(applied, y, dt)
        inputs[name] = InputFit(name, tau, rms, rms0, float(np.max(np.abs(applied))), r.t[:-1], applied, y,
                                lagged_means(applied, tau, dt))
    fit = LagFit(vehicle, dt, inputs, r.status, r.stop_reason, t_final)
    _CACHE[key] = fit
    return fit
