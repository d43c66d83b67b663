"""Drawing the thesis's figures: one PNG per closed-loop figure (ideal solid, MuJoCo dashed) and its caption.

matplotlib is imported on first use (Agg backend, through :mod:`nh_mujoco.runs.plotting`).
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from nh_mujoco.ideal import RunResult
from nh_mujoco.kinematics import get_model
from nh_mujoco.thesis.catalogue import DT, ERRATA_APPLIED, INPUT_QUANTITIES, Figure
from nh_mujoco.thesis.quantities import quantity_series, side_name
from nh_mujoco.thesis.runs import CaseResult, Side

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure as MplFigure
    from matplotlib.lines import Line2D

FIG_SIZE = (9.0, 5.6)
FIG_DPI = 100
FIG_SIZE_PX = (int(FIG_SIZE[0] * FIG_DPI), int(FIG_SIZE[1] * FIG_DPI))
"""Size of every PNG [px] (width, height)."""

STYLE: dict[str, dict[str, Any]] = {"kinematic": dict(ls="-", lw=1.6), "mujoco": dict(ls="--", lw=1.3)}
LEGEND = {"kinematic": "ideal (kinematic)", "mujoco": "MuJoCo"}
STOP_COLOR = {"kinematic": "k", "mujoco": "tab:red"}


def _short_reason(reason: str) -> str:
    """A stop reason without its time (the line gives it)."""
    return reason.rsplit(" at t=", 1)[0]


# --- the caption -----------------------------------------------------------------------------------

def _backends_text(fig: Figure, case: CaseResult) -> str:
    """The caption's last sentence: which runs the figure shows."""
    if not fig.has_physics:
        return " Ideal only: no MuJoCo model of this plant."
    if case.physics is None:
        return f" Ideal only: {case.physics_absent}."
    if case.physics.run is None:
        return f" Ideal only: the IC cannot be realised in MuJoCo ({case.physics.refused})."
    return (" Solid: ideal kinematic model; dashed: MuJoCo (servo layer and physics at their defaults, "
            "same law, gains and IC; inputs as commanded by the law, before the servo limits).")


def caption_text(fig: Figure, case: CaseResult) -> str:
    """The full caption (README): what is plotted, from what, with which ERRATA."""
    ic = fig.thesis_ic
    q0 = ", ".join(f"{v:.4g}" for v in ic.physical())
    model = get_model(fig.vehicle)
    gains = case.ideal.config["gains"] if case.ideal.config else {}
    g = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in gains.items())
    errata = "; ".join(f"{i} ({d})" for i, d in ERRATA_APPLIED.get((fig.vehicle, fig.law), ()))
    overrides = f" (overrides: {dict(fig.gains)})" if fig.gains else " (the thesis values are the defaults)"
    text = (f"Thesis Fig. {fig.number}: {fig.caption}. Here: {fig.law} on {fig.vehicle}, IC {ic.label} "
            f"{tuple(ic.printed)} ({ic.form}) = q0 ({', '.join(model.state_names)}) = ({q0}); gains {g or 'none'}"
            f"{overrides}; "
            f"dt = {DT:g} s, horizon {case.t_final:g} s. ERRATA applied by the law's implementation: "
            f"{errata or 'none'}.")
    if fig.see_errata:
        text += f" See also ERRATA {', '.join(fig.see_errata)}."
    return text + _backends_text(fig, case)


# --- the PNG ---------------------------------------------------------------------------------------

class _Drawn:
    """What drawing the curves left for the rest of the figure: legend handles, y label, notes, extent."""

    def __init__(self) -> None:
        self.handles: list[Line2D] = []
        self.ylabel = ""
        self.notes: list[str] = []
        self.t_ends: list[float] = []
        self.ymax = 0.0
        self.stops: list[tuple[Side, RunResult]] = []


def _draw_curves(ax: Axes, fig: Figure, case: CaseResult, sides: list[Side], colors: list[str]) -> _Drawn:
    """Every quantity of every run on ``ax`` (one colour per curve, one line style per backend)."""
    from matplotlib.lines import Line2D

    drawn = _Drawn()
    labels_done = False
    for side in sides:
        if side.run is None:
            continue
        for quantity in fig.quantities:
            series, drawn.ylabel, qnotes = quantity_series(fig, case, side, quantity)
            drawn.notes += qnotes
            for i, s in enumerate(series):
                kw = dict(color=colors[i % len(colors)], **STYLE[side.backend])
                lab = s.label if not labels_done else None
                if s.step:
                    ax.step(s.t, s.y, where="post", label=lab, **kw)
                else:
                    ax.plot(s.t, s.y, label=lab, **kw)
                if lab:
                    drawn.handles.append(Line2D([], [], color=kw["color"], lw=2.0, label=s.label))
                finite = s.y[np.isfinite(s.y)]
                if finite.size:
                    drawn.ymax = max(drawn.ymax, float(np.max(np.abs(finite))))
            labels_done = True
        r = side.run
        drawn.t_ends.append(r.t_stop)
        if r.status in ("singular", "diverged"):
            drawn.stops.append((side, r))
    return drawn


def _set_axes(ax: Axes, case: CaseResult, drawn: _Drawn) -> None:
    """Time axis up to the last stop (or the horizon), symlog for large values, and the stop markers."""
    t_end = max(drawn.t_ends) if drawn.t_ends else case.t_final
    if t_end < case.t_final - 1e-9:
        t_end = min(case.t_final, t_end * 1.1 + 2 * DT)
        drawn.notes.append(f"time axis ends at {t_end:.3g} s: the runs stop before the horizon ({case.t_final:g} s)")
    ax.set_xlim(0.0, t_end)
    if drawn.ymax > 1e3:
        ax.set_yscale("symlog", linthresh=1.0)
        drawn.ylabel += " (symlog scale)"
    for side, r in drawn.stops:
        c = STOP_COLOR[side.backend]
        ax.axvline(r.t_stop, color=c, ls=":", lw=1.2)
        ax.text(r.t_stop, 0.98, f" {side_name(side)} stops: {r.status}, t = {r.t_stop:.3g} s ",
                transform=ax.get_xaxis_transform(), rotation=90, va="top", ha="right", fontsize=7, color=c)
        drawn.notes.append(f"{side_name(side)} stops at t = {r.t_stop:.3g} s: {_short_reason(r.stop_reason)}")


def _run_notes(fig: Figure, case: CaseResult) -> list[str]:
    """Notes on which runs the figure shows (MuJoCo inputs before the servo, ideal only, no ideal run)."""
    notes = []
    if case.physics is not None and case.physics.run is not None and set(fig.quantities) & INPUT_QUANTITIES:
        notes.append("MuJoCo inputs: as commanded by the law (before the servo layer's limits)")
    if case.physics is not None and case.physics.run is None:
        notes.append(f"ideal only — MuJoCo: {case.physics.refused}")
    elif case.physics is None:
        notes.append(f"ideal only — {case.physics_absent}")
    if case.ideal.run is None:
        notes.append(f"no ideal run: {case.ideal.refused}")
    return notes


def _legends(ax: Axes, drawn: _Drawn, sides: list[Side]) -> None:
    """Axis labels, grid, the legend of the quantities and the legend of the models."""
    from matplotlib.lines import Line2D

    ax.set_xlabel("t [s]")
    ax.set_ylabel(drawn.ylabel + " [units in the legend]")
    ax.grid(True, alpha=0.3)
    leg1 = ax.legend(handles=drawn.handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=7.5,
                     title="quantity", title_fontsize=8)
    ax.add_artist(leg1)
    style_handles = [Line2D([], [], color="0.3", label=LEGEND[s.backend], **STYLE[s.backend])
                     for s in sides if s.run is not None]
    ax.legend(handles=style_handles, loc="lower left", bbox_to_anchor=(1.02, 0.0), fontsize=8, title="model",
              title_fontsize=8)


def _headings(mpl_fig: MplFigure, fig: Figure, case: CaseResult, notes: list[str]) -> None:
    """Title, the line of run statuses and ERRATA, and the notes at the bottom."""
    ideal_s = case.ideal.run.status if case.ideal.run is not None else "singular at t=0"
    phys_s = ("" if case.physics is None else
              f" | MuJoCo: {case.physics.run.status if case.physics.run is not None else 'IC not realisable'}")
    errata = ", ".join(i for i, _ in ERRATA_APPLIED.get((fig.vehicle, fig.law), ()))
    title = textwrap.fill(f"Fig. {fig.number}: {fig.caption}", 115)
    mpl_fig.text(0.5, 0.985, title, ha="center", va="top", fontsize=10)
    mpl_fig.text(0.5, 0.985 - 0.032 * (title.count("\n") + 1) - 0.008,
                 f"{fig.law} on {fig.vehicle}, IC {fig.ic} | ideal: {ideal_s}{phys_s} | "
                 f"ERRATA applied: {errata or 'none'}", ha="center", va="top", fontsize=8)
    body = "\n".join(textwrap.fill(n, 150) for n in dict.fromkeys(notes))
    mpl_fig.text(0.01, 0.01, body, ha="left", va="bottom", fontsize=7)


def plot_figure(fig: Figure, case: CaseResult, path: Path) -> dict[str, list[str]]:
    """Draw one figure to ``path`` (PNG, :data:`FIG_SIZE_PX`); returns {"notes": [...]}."""
    import matplotlib.pyplot as plt

    from nh_mujoco.runs import plotting  # noqa: F401  (selects the Agg backend before the first figure)

    mpl_fig = plt.figure(figsize=FIG_SIZE, dpi=FIG_DPI)
    ax = mpl_fig.add_axes((0.08, 0.25, 0.60, 0.58))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    sides = [case.ideal] + ([case.physics] if case.physics is not None else [])
    drawn = _draw_curves(ax, fig, case, sides, colors)
    _set_axes(ax, case, drawn)
    notes = drawn.notes + _run_notes(fig, case)
    _legends(ax, drawn, sides)
    _headings(mpl_fig, fig, case, notes)
    mpl_fig.savefig(path, dpi=FIG_DPI, metadata={"Software": None})
    plt.close(mpl_fig)
    return {"notes": list(dict.fromkeys(notes))}
