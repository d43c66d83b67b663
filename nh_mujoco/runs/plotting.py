"""Matplotlib figures of runs (Agg backend; no display needed)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

if TYPE_CHECKING:
    from nh_mujoco.ideal import RunResult

UNITS = {"x": "m", "y": "m", "theta": "rad", "theta0": "rad", "theta1": "rad", "phi": "rad",
         "phi0": "rad", "phi1": "rad", "v": "m/s", "omega": "rad/s", "phi_rate": "rad/s",
         "phi0_rate": "rad/s", "phi1_rate": "rad/s"}


def axis_label(name: str) -> str:
    unit = UNITS.get(name)
    return f"{name} [{unit}]" if unit else name


def plot_run(r: RunResult, path: Path, *, title: str = "", goal: Sequence[float] | None = None) -> None:
    """States and inputs against time, and the x-y path (vehicles) or x1-x2 portrait (plants);
    ``goal``: the goal pose (x, y, heading) of the run, None for the origin."""
    m = r.model
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5), constrained_layout=True)
    ax_q, ax_u, ax_p = axes
    for c, name in enumerate(m.state_names):
        ax_q.plot(r.t, r.q[:, c], label=axis_label(name))
    ax_q.set(xlabel="t [s]", ylabel="state", title="states")
    ax_q.legend(fontsize=8)
    for c, name in enumerate(m.input_names):
        ax_u.step(r.t, r.u[:, c], where="post", label=axis_label(name))
    ax_u.set(xlabel="t [s]", ylabel="input", title="inputs (zero-order hold)")
    ax_u.legend(fontsize=8)
    a, b = (m.index("x"), m.index("y")) if m.vehicle else (0, 1)
    ax_p.plot(r.q[:, a], r.q[:, b], lw=1.5)
    ax_p.plot(r.q[0, a], r.q[0, b], "o", label="start")
    ax_p.plot(*(goal[:2] if goal is not None else (0.0, 0.0)), "k*", ms=10, label="goal")
    ax_p.set(xlabel=axis_label(m.state_names[a]), ylabel=axis_label(m.state_names[b]),
             title="x-y path" if m.vehicle else "phase portrait")
    if m.vehicle:
        ax_p.set_aspect("equal", adjustable="datalim")
    ax_p.legend(fontsize=8)
    fig.suptitle(f"{title}: {r.status} ({r.stop_reason})", fontsize=10)
    fig.savefig(path, dpi=100)
    plt.close(fig)
