"""Errata of the thesis's *models* and of the chained algorithm's statement (docs/ERRATA.md, items M1-M4, C1).

The errata of the laws are pinned beside the laws (tests/test_ch3.py, test_ch4.py,
test_aismc.py, test_sstsmc.py, test_chained.py); docs/ERRATA.md names each test.
"""

import numpy as np

from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.chained import CHAINED

RNG = np.random.default_rng(7)


def _car_motion(n=200):
    """Random car states (psi, x, y, theta order of ch. 3) and their velocities from our model."""
    car = get_model("car")
    q = RNG.uniform(-1.2, 1.2, (n, 4))
    u = RNG.uniform(-1, 1, (n, 2))
    qd = car.f(q, u)
    x, y, th, ph = q.T
    xd, yd, thd, phd = qd.T
    return (ph, x, y, th), (phd, xd, yd, thd)


def test_M1_car_constraints_hold_for_our_model_and_printed_3_4_misses_the_psi_column():
    (ps, x, y, th), (psd, xd, yd, thd) = _car_motion()
    # no-slip constraints (3.2), (3.3) with l = 1
    assert np.max(np.abs(np.sin(th) * xd - np.cos(th) * yd)) < 1e-12
    assert np.max(np.abs(np.sin(th + ps) * xd - np.cos(th + ps) * yd - np.cos(ps) * thd)) < 1e-12
    # (3.4) as printed, applied to q' = (psi', x', y', theta'): rows [s, -c, 0, 0] and [s, -c, -cos, 0]
    printed_row1 = np.sin(th) * psd - np.cos(th) * xd
    assert np.max(np.abs(printed_row1)) > 0.1


def test_M1_printed_section_3_2_model_swaps_theta_and_y_rows():
    (ps, x, y, th), (psd, xd, yd, thd) = _car_motion()
    u2 = xd / np.cos(th)
    # printed: q' = (psi', x', theta', y') = g1 u1 + (0, cos, sin, tan psi) u2, i.e. theta' = sin(theta) u2
    printed_thd = np.sin(th) * u2
    assert np.max(np.abs(printed_thd - thd)) > 0.1
    assert np.max(np.abs(np.tan(ps) * u2 - thd)) < 1e-12        # (5.37)/(6.29): theta' = tan(psi) u2


def test_M2_car_trailer_is_5_56_with_front_wheel_speed():
    m = get_model("car_trailer")
    q = RNG.uniform(-1.2, 1.2, (200, 5))
    u1, u2 = RNG.uniform(-1, 1, (2, 200))
    x, y, th, ph, th1 = q.T
    # (5.56), l = d = 1, thesis state (x1..x5) = (x, y, steering, heading, trailer heading)
    printed = np.stack([np.cos(ph) * np.cos(th) * u1, np.cos(ph) * np.sin(th) * u1, u2,
                        np.sin(ph) * u1, np.sin(th - th1) * np.cos(ph) * u1], axis=-1)
    ours = m.f(q, np.stack([np.cos(ph) * u1, u2], axis=-1))   # v = cos(phi) u1
    ours_thesis_order = ours[:, [0, 1, 3, 2, 4]]
    assert np.max(np.abs(ours_thesis_order - printed)) < 1e-12


def test_M3_firetruck_is_6_34():
    m = get_model("firetruck")
    q = RNG.uniform(-1.2, 1.2, (200, 6))
    u = RNG.uniform(-1, 1, (200, 3))
    x, y, th0, ph0, th1, ph1 = q.T
    # (6.34): z = (x, y, phi0, theta0, phi1, theta1), g0 u1 + g2 u2 + g3 u3
    g0 = np.stack([np.cos(th0), np.sin(th0), 0 * x, np.tan(ph0), 0 * x,
                   -np.sin(th1 - th0 + ph1) / np.cos(ph1)], axis=-1)
    printed = g0 * u[:, :1]
    printed[:, 2] += u[:, 1]
    printed[:, 4] += u[:, 2]
    ours = m.f(q, u)[:, [0, 1, 3, 2, 5, 4]]
    assert np.max(np.abs(ours - printed)) < 1e-12


def test_C1_step_1_chain_is_x_i_dot_equals_x_i_minus_1():
    """(6.3) prints x(n-1)' = x(n-1); with v1 = 1 the chained form (6.2) gives x(n-1)' = x(n-2)."""
    for cf in CHAINED.values():
        x = RNG.normal(size=(5, cf.n))
        v = np.column_stack([np.ones(5), RNG.normal(size=(5, cf.n - 1))])[:, : 1 + len(cf.chains)]
        xd = cf.rhs(x, v)
        for chain in cf.chains:
            for a, b in zip(chain[:-1], chain[1:], strict=False):
                assert np.array_equal(xd[:, b], x[:, a])       # x_b' = x_{b-1}, not x_b
                assert not np.allclose(xd[:, b], x[:, b])


def test_every_test_named_in_docs_errata_exists():
    import re
    from pathlib import Path
    root = Path(__file__).resolve().parents[1]
    text = (root / "docs" / "ERRATA.md").read_text()
    current = None
    named = 0
    for m in re.finditer(r"`(?:(test_\w+\.py))?::(test_\w+\*?)`", text):
        current = m.group(1) or current
        src = (root / "tests" / current).read_text()
        name = m.group(2)
        tail = "" if name.endswith("*") else r"\("
        pattern = "def " + re.escape(name.rstrip("*")) + tail
        assert re.search(pattern, src), f"docs/ERRATA.md names {current}::{name}, which does not exist"
        named += 1
    assert named >= 40
