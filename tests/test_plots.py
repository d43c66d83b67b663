"""The figures stay readable: the inputs of a run whose law blows up, log-axis tick labels, the overlay's
log axis (issue 13, "The README and the reports, as a newcomer reads them")."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import nh_mujoco
from nh_mujoco.runs import plotting
from nh_mujoco.runs.plotting import plt


@pytest.fixture(scope="module")
def blowup():
    """Astolfi's law on the MuJoCo car from Fig. 6.9's initial state: once the steering angle sits at its
    range the law commands phi_rate up to ~7e10 rad/s; the servo applies at most 3."""
    return nh_mujoco.simulate("car", "astolfi", q0_chained=[1, -2, 3, -4], backend="mujoco", t_final=15).run(0)


def test_the_input_axis_of_a_blowing_up_run_keeps_the_applied_range(blowup, tmp_path):
    r = blowup
    applied = np.stack([r.extra[f"{n}_applied"] for n in r.model.input_names], axis=1)
    assert np.abs(r.u).max() > 1e9 and np.abs(applied).max() <= 3.0 + 1e-9
    fig = plotting.figure_run(r, title="astolfi on car")
    try:
        ax = fig.axes[1]
        lo, hi = ax.get_ylim()
        a_lo, a_hi = float(applied.min()), float(applied.max())
        assert lo <= a_lo and hi >= a_hi                       # every applied value is on the axes
        assert (hi - lo) <= 1.2 * (a_hi - a_lo)                # and the axes are no wider than ~its range
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "v [m/s], applied" in labels and "phi_rate [rad/s], applied" in labels
        cmd = [s for s in labels if s.startswith("phi_rate commanded, where limited")]
        assert len(cmd) == 1 and "7.33e+10" in cmd[0], labels        # the commanded range is named
    finally:
        plt.close(fig)
    plotting.plot_run(r, tmp_path / "plot.png", title="astolfi on car")
    assert (tmp_path / "plot.png").stat().st_size > 10_000


def test_commands_a_little_beyond_the_applied_range_are_shown_whole():
    r = nh_mujoco.simulate("unicycle", "aicardi", q0=[-1, 1, 2], t_final=1.0, backend="mujoco").run(0)
    applied = np.stack([r.extra[f"{n}_applied"] for n in r.model.input_names], axis=1)
    assert r.u.min() < applied.min() - 1.0              # the servo limited omega (-7.85 commanded, ~-4 applied)
    fig = plotting.figure_run(r)
    try:
        lo, hi = fig.axes[1].get_ylim()
        assert lo <= r.u.min() and hi >= r.u.max()
        assert hi - lo <= plotting.COMMAND_FACTOR * 1.1 * (applied.max() - applied.min())
    finally:
        plt.close(fig)


def test_a_kinematic_run_draws_its_commanded_inputs_and_clips_a_blow_up():
    run = nh_mujoco.simulate("car", "astolfi", q0_chained=[1, -2, 3, -4], t_final=15)
    r = run.run(0)
    assert not r.extra
    fig = plotting.figure_run(r)                  # no blow-up: the full range, nothing clipped
    try:
        lo, hi = fig.axes[1].get_ylim()
        assert lo <= r.u.min() and hi >= r.u.max() and hi - lo <= 1.2 * (r.u.max() - r.u.min())
        assert fig.axes[1].get_title() == "inputs (zero-order hold)"
    finally:
        plt.close(fig)
    u = r.u.copy()
    u[-5:, 1] = 1e10                              # a blow-up in the last periods
    fig = plotting.figure_run(dataclasses.replace(r, u=u))
    try:
        ax = fig.axes[1]
        lo, hi = ax.get_ylim()
        core = np.percentile(u, [1, 99])
        assert hi < 1e3 and hi - lo <= 1.5 * (core[1] - core[0])
        assert "1-99 %" in ax.get_title()
        assert any("1e+10" in t.get_text() for t in ax.get_legend().get_texts())
    finally:
        plt.close(fig)


def test_robust_limits():
    assert plotting.robust_limits([0.0, 1.0]) == (-0.05, 1.05, False)
    lo, hi, clipped = plotting.robust_limits(np.r_[np.linspace(-1, 1, 1000), 1e10, np.inf, np.nan])
    assert clipped and -1.2 < lo < -0.9 and 0.9 < hi < 1.2
    assert plotting.robust_limits([2.0, 2.0])[:2] == pytest.approx((1.8, 2.2))
    assert plotting.robust_limits([np.nan]) == (-1.0, 1.0, False)


# --- log axes: few labels, none overlapping ---------------------------------------------------------------


def log_labels(fig, axis):
    """The drawn major tick labels of a log ``axis`` (window extents) after ``fig`` is drawn; asserts that no
    minor tick is labelled."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    lo, hi = sorted(axis.get_view_interval())
    assert not any(t.get_text() for t in axis.get_minorticklabels()), "labelled minor ticks"
    locs = axis.get_majorticklocs()
    labels = [lab for loc, lab in zip(locs, axis.get_majorticklabels(), strict=False)
              if lo * (1 - 1e-9) <= loc <= hi * (1 + 1e-9) and lab.get_visible() and lab.get_text()]
    return [lab.get_window_extent(renderer) for lab in labels]


def assert_readable(fig, axis, *, at_least=2, at_most=plotting.MAX_LOG_LABELS):
    boxes = log_labels(fig, axis)
    assert at_least <= len(boxes) <= at_most, len(boxes)
    key = (lambda b: (b.x0, b.x1)) if axis.axis_name == "x" else (lambda b: (b.y0, b.y1))
    spans = sorted(key(b) for b in boxes)
    for (_, end), (start, _) in zip(spans, spans[1:], strict=False):
        assert start >= end, f"tick labels overlap: {spans}"


@pytest.mark.parametrize("lo, hi", [(1e-12, 1.0), (1e-6, 1e6), (0.25, 8.0), (0.3, 10.0), (0.3, 2.0), (0.02, 0.05),
                                    (1.1, 1.3), (1e-3, 3.0), (7e-3, 30.0)])
@pytest.mark.parametrize("which", ["x", "y"])
def test_readable_log_axis_labels_do_not_overlap(lo, hi, which):
    fig, ax = plt.subplots(figsize=(5, 3.5))
    try:
        ax.plot([lo, hi], [lo, hi])
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        axis = ax.xaxis if which == "x" else ax.yaxis
        plotting.readable_log_axis(axis)
        assert_readable(fig, axis)
    finally:
        plt.close(fig)


@pytest.fixture(scope="module")
def servo_limits_analysis():
    """The committed servo-limits report's rows, analysed against its study file (no runs)."""
    import json
    from pathlib import Path

    import pandas as pd

    from nh_mujoco.studies.report import analyse
    from nh_mujoco.studies.spec import load_study
    root = Path(__file__).resolve().parents[1]
    report = root / "reports/studies/servo_limits_car"
    study = load_study(root / "studies/servo_limits_car.toml", check=False).record()
    summary = json.loads((report / "summary.json").read_text())
    return analyse(pd.read_parquet(report / "results.parquet"), study, heatmap=summary["heatmap"])


@pytest.mark.parametrize("axis", ["speed", "steer_rate", "q0_norm"])
def test_the_vs_plots_of_the_servo_limits_report_have_readable_log_axes(servo_limits_analysis, axis):
    from nh_mujoco.studies.report.rendering import figure_vs_axis
    fig = figure_vs_axis(servo_limits_analysis, axis)
    try:
        logs = [a for ax in fig.axes if ax.get_visible() for a in (ax.xaxis, ax.yaxis) if a.get_scale() == "log"]
        assert len(logs) >= 3
        for a in logs:
            assert_readable(fig, a)
    finally:
        plt.close(fig)


def test_the_deviation_histograms_have_readable_log_axes(servo_limits_analysis):
    from nh_mujoco.studies.report.rendering import figure_deviations
    fig = figure_deviations(servo_limits_analysis)
    try:
        logs = [ax.xaxis for ax in fig.axes if ax.get_visible()]
        assert len(logs) == 2 and all(a.get_scale() == "log" for a in logs)
        for a in logs:
            assert_readable(fig, a)
    finally:
        plt.close(fig)


def test_the_overlay_log_axis_starts_near_the_data_not_at_1e_12():
    from nh_mujoco.comparison import plots
    from nh_mujoco.comparison.compare import compare, deviation_series
    c = compare("unicycle", "aicardi", q0=[-1.0, 1.0, 2.0], t_final=2.0, dt=0.01)
    _, dp, _ = deviation_series(c.stages["mujoco"], c.stages["ideal_fine"], c.metrics["heading_state"], c.model)
    assert dp[0] == 0.0                             # t = 0: the deviation that dragged the axis to 1e-12
    fig = plots.figure_overlay(c)
    try:
        ax = fig.axes[1]
        lo, hi = ax.get_ylim()
        drawn = np.concatenate([ln.get_ydata() for ln in ax.get_lines()]).astype(float)
        drawn = drawn[np.isfinite(drawn)]
        assert drawn.min() > 0 and lo <= drawn.min() and hi >= drawn.max()
        assert lo >= drawn.min() / 2 and lo > 1e-8 * hi            # no decades of empty axis below the data
        assert_readable(fig, ax.yaxis)
    finally:
        plt.close(fig)
