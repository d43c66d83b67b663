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
