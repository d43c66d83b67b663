"""Figures of a comparison: overlay of the budget's stages, states ideal vs physics, the lag fit."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from nh_mujoco.runs.plotting import axis_label, log_floor, plt, readable_log_axis  # plt: pyplot on Agg

if TYPE_CHECKING:
    from nh_mujoco.comparison.compare import Comparison
    from nh_mujoco.comparison.lag import LagFit

# one colour per stage, the ideal reference and the physics run drawn heavier
STYLE: dict[str, dict[str, Any]] = {
    "ideal_fine": dict(color="0.55", lw=1.0, ls=":"),
    "ideal": dict(color="tab:blue", lw=2.0),
    "servo_limits": dict(color="tab:green", lw=1.2, ls="--"),
    "actuator_lag": dict(color="tab:purple", lw=1.2, ls="-."),
    "mujoco": dict(color="tab:red", lw=2.0),
}
LOG_DECADES = 8.0
"""The log axis of the position deviation spans at most this many decades below its largest value; exact
zeros (at t = 0, or stages that are bit-identical) are not drawn: a stage identical throughout says so in the
legend."""


def _title(c: Comparison) -> str:
    cfg = c.config
    return f"{cfg['controller']} on {cfg['vehicle']}, q0 = {np.round(cfg['q0'], 3).tolist()}"


def plot_overlay(c: Comparison, path: Path) -> None:
    """:func:`figure_overlay` written to ``path``."""
    fig = figure_overlay(c)
    try:
        fig.savefig(path, dpi=100)
    finally:
        plt.close(fig)


def figure_overlay(c: Comparison) -> Any:
    """x-y paths of all stages; position deviation of each stage from ``ideal_fine`` and of physics from
    the ideal reference; heading deviation from the ideal reference."""
    from nh_mujoco.comparison.compare import deviation_series
    m, heading = c.model, c.metrics["heading_state"]
    fig, (ax_p, ax_d, ax_h) = plt.subplots(1, 3, figsize=(17, 5), constrained_layout=True)
    for key, s in c.stages.items():
        ax_p.plot(m.get(s.q, "x"), m.get(s.q, "y"), label=s.label, **STYLE[key])
    q0 = c.stages["ideal"].q[0]
    ax_p.plot(m.get(q0, "x"), m.get(q0, "y"), "ko", ms=5, label="start")
    goal = c.config.get("goal") or (0.0, 0.0, 0.0)
    ax_p.plot(goal[0], goal[1], "k*", ms=10, label="goal")
    ax_p.set(xlabel=axis_label("x"), ylabel=axis_label("y"), title="reference-point paths: ideal stages vs physics")
    ax_p.set_aspect("equal", adjustable="datalim")
    ax_p.legend(fontsize=7)
    first = c.stages["ideal_fine"]
    curves: list[tuple[np.ndarray, np.ndarray, str, dict[str, Any]]] = []
    for key in ("ideal", "servo_limits", "actuator_lag", "mujoco"):
        t, dp, _ = deviation_series(c.stages[key], first, heading, m)
        curves.append((t, dp, f"{c.stages[key].label} vs {first.label}", STYLE[key]))
    t, dp, _ = deviation_series(c.stages["mujoco"], c.stages["ideal"], heading, m)
    curves.append((t, dp, "MuJoCo vs ideal reference", dict(color="k", lw=1.0)))
    for t, dp, label, style in curves:
        zero = not np.any(dp > 0)
        ax_d.semilogy(t, np.where(dp > 0, dp, np.nan), label=label + (" (0 throughout: not drawn)" if zero else ""),
                      **style)
    floor = log_floor([dp for _, dp, _, _ in curves], decades=LOG_DECADES)
    top = max((float(np.nanmax(dp)) for _, dp, _, _ in curves if np.any(dp > 0)), default=1.0)
    ax_d.set_ylim(floor / 1.5, max(top, floor * 10) * 1.5)
    readable_log_axis(ax_d.yaxis)
    ax_d.set(xlabel="t [s]", ylabel="position deviation [m] (log)", title="position deviation vs time")
    ax_d.legend(fontsize=7)
    for key in ("servo_limits", "actuator_lag", "mujoco"):
        t, _, dh = deviation_series(c.stages[key], c.stages["ideal"], heading, m)
        ax_h.plot(t, dh, label=f"{c.stages[key].label} vs ideal reference", **STYLE[key])
    ax_h.set(xlabel="t [s]", ylabel=f"{heading} deviation [rad] (wrapped)",
             title="heading deviation from the ideal reference")
    ax_h.legend(fontsize=7)
    fig.suptitle(f"{_title(c)}: budget overlay (ideal_fine = {c.config['ideal_fine']})", fontsize=10)
    return fig


def plot_states(c: Comparison, path: Path) -> None:
    """Each state and input against time: ideal reference vs MuJoCo, stages ``servo_limits`` and
    ``actuator_lag`` thin."""
    m = c.model
    names = list(m.state_names) + list(m.input_names)
    cols = 3
    rows = int(np.ceil(len(names) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(15, 3.3 * rows), constrained_layout=True, squeeze=False)
    for ax, name in zip(axes.flat, names, strict=False):
        is_state = name in m.state_names
        for key in ("ideal", "servo_limits", "actuator_lag", "mujoco"):
            s = c.stages[key]
            y = m.get(s.q, name) if is_state else s.u[:, m.input_index(name)]
            label = {"ideal": "ideal reference", "servo_limits": "+ servo limits", "actuator_lag": "+ actuator lag",
                     "mujoco": "MuJoCo" + ("" if is_state else ", applied")}[key]
            if is_state:
                ax.plot(s.t, y, label=label, **STYLE[key])
            else:
                ax.step(s.t, y, where="post", label=label, **STYLE[key])
        if not is_state:
            # the law's own command can be orders of magnitude beyond what the servo applies (it is
            # limited): the axes keep the applied commands' range and the command is drawn clipped to it
            lo, hi = ax.get_ylim()
            e = c.stages["mujoco"]
            cmd = e.result.u[:len(e.t), m.input_index(name)]
            beyond = bool(np.any((cmd < lo) | (cmd > hi)))
            ax.step(e.t, cmd, where="post", color="tab:orange", lw=0.8,
                    label="MuJoCo, commanded by the law" + (" (beyond the axes: clipped)" if beyond else ""))
            ax.set_ylim(lo, hi)
        ax.set(xlabel="t [s]", ylabel=axis_label(name), title=("state " if is_state else "input ") + name)
        ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    fig.suptitle(f"{_title(c)}: ideal vs physics", fontsize=10)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_lag_fit(lag: LagFit, path: Path) -> None:
    """Per input: the servo's applied command, the MuJoCo response and the fitted first-order lag."""
    fits = list(lag.inputs.values())
    fig, axes = plt.subplots(1, len(fits), figsize=(5 * len(fits), 4), constrained_layout=True, squeeze=False)
    for ax, f in zip(axes.flat, fits, strict=False):
        ax.step(f.t, f.applied, where="post", color="0.5", lw=1.0, label="applied command (servo layer)")
        ax.plot(f.t + 0.5 * lag.dt, f.measured, color="tab:red", lw=1.5, label="MuJoCo, measured (period mean)")
        ax.plot(f.t + 0.5 * lag.dt, f.model, color="tab:blue", lw=1.0, ls="--",
                label=f"first-order lag, tau = {f.tau * 1e3:.3g} ms")
        ax.set(xlabel="t [s]", ylabel=axis_label(f.name),
               title=f"{f.name}: RMS error {f.rms:.3g} (no lag: {f.rms_no_lag:.3g})")
        ax.legend(fontsize=7)
    fig.suptitle(f"lag fit of the {lag.vehicle} servo layer (open-loop step test, dt = {lag.dt:g} s)", fontsize=10)
    fig.savefig(path, dpi=100)
    plt.close(fig)
