"""Matplotlib figures of runs (Agg backend; no display needed), and the axis helpers the comparison and
study plots share: :func:`robust_limits` (a linear axis that a blow-up does not flatten) and
:func:`readable_log_axis` (log-axis tick labels that never overlap)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import ticker  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.axis import Axis
    from matplotlib.figure import Figure

    from nh_mujoco.ideal import RunResult

UNITS = {"x": "m", "y": "m", "theta": "rad", "theta0": "rad", "theta1": "rad", "phi": "rad",
         "phi0": "rad", "phi1": "rad", "v": "m/s", "omega": "rad/s", "phi_rate": "rad/s",
         "phi0_rate": "rad/s", "phi1_rate": "rad/s"}

OUTLIER_FACTOR = 20.0
"""A linear axis keeps the central 98 % of its values (1st to 99th percentile, padded) when the full range is
more than this many times wider; the values beyond are marked at the axis edge and named in the legend."""
COMMAND_FACTOR = 3.0
"""plot.png of a MuJoCo run: the input axis spans the commanded inputs too when that widens it at most this
many times beyond the applied inputs' range (else the applied range, the commands beyond it marked)."""
MAX_LOG_LABELS = 7
"""At most this many labelled major ticks on a log axis."""


def axis_label(name: str) -> str:
    unit = UNITS.get(name)
    return f"{name} [{unit}]" if unit else name


def _finite(values: Any) -> np.ndarray:
    v = np.asarray(values, dtype=float).ravel()
    return v[np.isfinite(v)]


def _padded(lo: float, hi: float, pad: float) -> tuple[float, float]:
    span = hi - lo
    if span <= 0:                                 # a constant: a band around it
        half = max(abs(hi) * 0.1, 1e-3)
        return lo - half, hi + half
    return lo - pad * span, hi + pad * span


def robust_limits(values: Any, *, pad: float = 0.05) -> tuple[float, float, bool]:
    """``(lo, hi, clipped)``: y-limits of a linear axis for ``values`` (any shape; non-finite ignored).

    The full range, padded by ``pad`` of it, unless it is more than :data:`OUTLIER_FACTOR` times wider than
    the 1st-99th percentile range: then that range (``clipped`` True), so that a law's blow-up in a few
    periods does not flatten everything else to a line at zero."""
    v = _finite(values)
    if not len(v):
        return -1.0, 1.0, False
    lo, hi = float(v.min()), float(v.max())
    p_lo, p_hi = (float(x) for x in np.percentile(v, [1, 99]))
    if p_hi > p_lo and hi - lo > OUTLIER_FACTOR * (p_hi - p_lo):
        return (*_padded(p_lo, p_hi, 2 * pad), True)
    return (*_padded(lo, hi, pad), False)


def _visible(locator: ticker.Locator, lo: float, hi: float) -> np.ndarray:
    v = np.asarray(locator.tick_values(lo, hi), dtype=float)
    return v[(v >= lo * (1 - 1e-9)) & (v <= hi * (1 + 1e-9))]


def readable_log_axis(axis: Axis, max_labels: int = MAX_LOG_LABELS) -> None:
    """A log axis whose tick labels do not overlap: between 2 and ``max_labels`` labelled major ticks (1-2-5
    steps labelled ``%g`` over less than 2.5 decades; decades, every other decade and so on over a wider range;
    1-9 steps or evenly spaced values over a range too narrow for those) and unlabelled minor ticks. Call it
    after the data and any limits are set (:func:`readable_log_axes` does it for every log axis of a figure)."""
    lo, hi = sorted(axis.get_view_interval())
    if not (lo > 0 and hi > lo):
        return
    plain = ticker.FuncFormatter(lambda x, _pos: f"{x:g}")
    choice: tuple[ticker.Locator, ticker.Formatter] | None = None
    decades = float(np.log10(hi / lo))
    steps: list[tuple[tuple[float, ...], ticker.Formatter]] = [((1.0,), ticker.LogFormatterSciNotation()),
                                                                ((1.0, 2.0, 5.0), plain),
                                                                (tuple(float(k) for k in range(1, 10)), plain)]
    if decades < 2.5:                            # 0.02, 0.05, 0.1, ... rather than two bare decades
        steps = [steps[1], steps[0], steps[2]]
    for subs, fmt in steps:
        loc = ticker.LogLocator(base=10, subs=subs, numticks=max_labels)
        n = len(_visible(loc, lo, hi))
        if 2 <= n <= max_labels:
            choice = (loc, fmt)
            break
    if choice is None:                           # a range narrower than 1-9 steps resolve: plain values
        values = _visible(ticker.MaxNLocator(nbins=min(4, max_labels)), lo, hi)
        choice = (ticker.FixedLocator(values.tolist()), ticker.FuncFormatter(lambda x, _pos: f"{x:.3g}"))
    axis.set_major_locator(choice[0])
    axis.set_major_formatter(choice[1])
    axis.set_minor_locator(ticker.LogLocator(base=10, subs=[float(k) for k in range(2, 10)], numticks=12))
    axis.set_minor_formatter(ticker.NullFormatter())


def readable_log_axes(fig: Figure, max_labels: int = MAX_LOG_LABELS) -> None:
    """:func:`readable_log_axis` on every log-scaled x and y axis of ``fig`` (call it once it is complete)."""
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if ax.get_visible() and axis.get_scale() == "log":
                readable_log_axis(axis, max_labels)


def log_floor(series: Any, *, decades: float = 8.0) -> float:
    """Lower limit of a log axis of ``series`` (arrays; zeros and non-finite ignored): the smallest positive
    value, but no more than ``decades`` below the largest (exact zeros, e.g. at t = 0, are not drawn)."""
    pos = np.concatenate([v[v > 0] for v in (_finite(s) for s in series)] + [np.empty(0)])
    if not len(pos):
        return 1e-12
    return float(max(pos.min(), pos.max() * 10.0 ** -decades))


def input_series(r: RunResult) -> list[tuple[str, np.ndarray, np.ndarray | None]]:
    """``(name, commanded, applied)`` per input; ``applied`` is None for a kinematic run (what the law
    commands is what the plant gets)."""
    out: list[tuple[str, np.ndarray, np.ndarray | None]] = []
    for c, name in enumerate(r.model.input_names):
        applied = r.extra.get(f"{name}_applied")
        out.append((name, np.asarray(r.u[:, c], dtype=float),
                    None if applied is None else np.asarray(applied, dtype=float)[:len(r.t)]))
    return out


def _fmt(x: float) -> str:
    return f"{x:.3g}"


def draw_inputs(ax: Axes, r: RunResult) -> tuple[float, float]:
    """The inputs against time on ``ax``: for a MuJoCo run the servo's applied inputs, each commanded one
    drawn thin where the servo's limits changed it (and marked at the axis edge where beyond it, with its
    range in the legend); the y-limits keep the applied inputs' range (widened to the commanded ones' when
    that is at most :data:`COMMAND_FACTOR` times wider). Returns the y-limits."""
    series = input_series(r)
    physics = all(a is not None for _, _, a in series)
    shown = [a if a is not None else u for _, u, a in series]
    lo, hi, clipped = robust_limits(np.concatenate(shown))
    if physics:                   # commands a little beyond the applied range are shown whole
        both = np.concatenate(shown + [u for _, u, _ in series])
        lo_b, hi_b, cut = robust_limits(both)
        if not cut and np.isfinite(both).all() and hi_b - lo_b <= COMMAND_FACTOR * (hi - lo):
            lo, hi = lo_b, hi_b
    t = r.t
    for name, u, a in series:
        if a is None:
            (line,) = ax.step(t, u, where="post", label=axis_label(name))
            beyond = (u < lo) | (u > hi) | ~np.isfinite(u)
            if clipped and beyond.any():
                _mark_beyond(ax, t, u, lo, hi, line.get_color())
                line.set_label(f"{axis_label(name)} (range {_fmt(np.nanmin(u))} … {_fmt(np.nanmax(u))}: "
                               f"beyond the axes at ▲/▼)")
            continue
        (line,) = ax.step(t, a, where="post", label=f"{axis_label(name)}, applied")
        differs = ~np.isclose(u, a, rtol=1e-9, atol=1e-12)
        if differs.any():
            color = line.get_color()
            ax.step(t, np.where(differs, u, np.nan), where="post", color=color, lw=0.8, ls="--", alpha=0.8,
                    label=f"{name} commanded, where limited ({int(differs.sum())} of {len(u)} periods; range "
                          f"{_fmt(np.nanmin(u))} … {_fmt(np.nanmax(u))})")
            _mark_beyond(ax, t, u, lo, hi, color)
    ax.set_ylim(lo, hi)
    title = "inputs applied by the servo (zero-order hold)" if physics else "inputs (zero-order hold)"
    if clipped:
        title += "; axes: 1-99 % of the values"
    ax.set(xlabel="t [s]", ylabel="input", title=title)
    ax.legend(fontsize=7)
    return lo, hi


def _mark_beyond(ax: Axes, t: np.ndarray, u: np.ndarray, lo: float, hi: float, color: Any) -> None:
    """Small triangles at the top (bottom) edge of ``ax`` where ``u`` is above (below) the limits."""
    for sel, y, marker in ((u > hi) | (u == np.inf), hi, "^"), ((u < lo) | (u == -np.inf), lo, "v"):
        idx = np.flatnonzero(sel)
        if len(idx):
            idx = idx[::max(1, len(idx) // 100)]          # at most ~100 marks
            ax.plot(t[idx], np.full(len(idx), y), ls="none", marker=marker, ms=3, color=color, clip_on=False)


def figure_run(r: RunResult, *, title: str = "", goal: Sequence[float] | None = None) -> Figure:
    """States and inputs against time, and the x-y path (vehicles) or x1-x2 portrait (plants);
    ``goal``: the goal pose (x, y, heading) of the run, None for the origin."""
    m = r.model
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5), constrained_layout=True)
    ax_q, ax_u, ax_p = axes
    for c, name in enumerate(m.state_names):
        ax_q.plot(r.t, r.q[:, c], label=axis_label(name))
    ax_q.set(xlabel="t [s]", ylabel="state", title="states")
    ax_q.legend(fontsize=8)
    draw_inputs(ax_u, r)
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
    return fig


def plot_run(r: RunResult, path: Path, *, title: str = "", goal: Sequence[float] | None = None) -> None:
    """:func:`figure_run` written to ``path`` (png)."""
    fig = figure_run(r, title=title, goal=goal)
    try:
        fig.savefig(path, dpi=100)
    finally:
        plt.close(fig)
