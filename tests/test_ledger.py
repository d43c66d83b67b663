"""The stop ledger shared by the ideal and the physics loop (nh_mujoco.ideal.ledger.RunLedger)."""

from __future__ import annotations

import numpy as np
import pytest

from nh_mujoco.ideal.ledger import RunLedger
from nh_mujoco.kinematics import SingularSet


def test_a_fresh_ledger_has_every_run_active_and_unstopped():
    led = RunLedger(3, 10)
    assert len(led) == 3 and led.any_active() and led.active.tolist() == [True] * 3
    assert led.status.tolist() == ["", "", ""] and led.reason == ["", "", ""]
    assert led.stop_index.tolist() == [10] * 3 and led.last_command.tolist() == [9] * 3


def test_stop_is_recorded_once_and_the_first_reason_wins():
    led = RunLedger(3, 10)
    new = led.stop(np.array([False, True, False]), 4, "diverged", "first")
    assert new.tolist() == [1]
    assert led.active.tolist() == [True, False, True]
    assert (led.status[1], led.reason[1], led.stop_index[1], led.last_command[1]) == ("diverged", "first", 4, 3)
    # a later stop of the same run (by mask or by index) changes nothing
    assert led.stop(np.array([False, True, False]), 7, "singular", "second").size == 0
    assert led.stop(1, 8, "singular", "third", keep_command=True).size == 0
    assert (led.status[1], led.reason[1], led.stop_index[1], led.last_command[1]) == ("diverged", "first", 4, 3)
    # stopping a mix stops only the runs still going
    assert led.stop([0, 1], 6, "singular", "fourth", keep_command=True).tolist() == [0]
    assert (led.status[0], led.reason[0], led.stop_index[0], led.last_command[0]) == ("singular", "fourth", 6, 6)
    assert led.active.tolist() == [False, False, True] and led.any_active()
    led.stop(2, 0, "diverged", "at the start")
    assert not led.any_active() and led.last_command[2] == -1


def _set(name: str, column: int) -> SingularSet:
    return SingularSet(name, lambda q, p: q[:, column] - 1.0, f"q{column} = 1")


def test_mark_singular_stops_active_runs_that_cross_and_names_the_first_set():
    led = RunLedger(4, 10)
    led.stop(3, 2, "diverged", "earlier")
    q = np.zeros((4, 2))
    q_next = np.array([[2.0, 0.0], [2.0, 2.0], [0.0, 0.5], [2.0, 2.0]])   # run 1 crosses both sets, run 3 stopped
    hit = led.mark_singular((_set("a", 0), _set("b", 1)), None, q, q_next, 5, 0.05)
    assert hit.tolist() == [True, True, False, False]
    assert led.status.tolist() == ["singular", "singular", "", "diverged"]
    assert led.reason[1] == "entered singular set 'a' (q0 = 1) at t=0.05" and led.reason[3] == "earlier"
    assert led.stop_index.tolist() == [5, 5, 10, 2] and led.last_command.tolist() == [4, 4, 9, 1]


def test_the_last_command_is_held_on_stopped_rows():
    led = RunLedger(3, 4)
    U = np.arange(3 * 5 * 2, dtype=float).reshape(3, 5, 2) + 1.0
    led.stop(0, 2, "diverged", "non-finite input")                       # last command: row 1
    led.stop(1, 3, "diverged", "blew up", keep_command=True)             # last command: row 3
    expect = U.copy()
    led.hold_last_command(U)
    assert np.array_equal(U[0, :2], expect[0, :2]) and np.all(U[0, 2:] == expect[0, 1])
    assert np.array_equal(U[1, :4], expect[1, :4]) and np.all(U[1, 4:] == expect[1, 3])
    assert np.array_equal(U[2, :4], expect[2, :4]) and np.all(U[2, 4] == expect[2, 3])   # ran to the end
    led = RunLedger(1, 4)
    led.stop(0, 0, "diverged", "while settling")
    V = np.ones((1, 5, 2))
    led.hold_last_command(V)
    assert np.all(V == 0.0)                                               # no command applied: zeros


def test_values_after_the_stop_are_held_and_flags_after_the_last_command_zeroed():
    led = RunLedger(2, 4)
    led.stop(0, 1, "singular", "s")
    arr = np.arange(10, dtype=float).reshape(2, 5)
    led.hold_after_stop(arr)
    assert arr.tolist() == [[0, 1, 1, 1, 1], [5, 6, 7, 8, 9]]
    flags = np.ones((2, 5))
    led.zero_after_last_command(flags)
    assert flags.tolist() == [[1, 0, 0, 0, 0], [1, 1, 1, 1, 0]]


@pytest.mark.parametrize("domain", [False, True])
def test_the_compiled_crossing_test_is_the_numpy_formula(domain):
    """SingularSet.crossed_margins / crossed_where (one compiled pass) against the formula they replace:
    inside (|m1| <= tol, or m1 <= tol for a domain; NaN inside) or a sign change of the margin."""
    rng = np.random.default_rng(4)
    ss = SingularSet("s", lambda q, p: q[:, 0], "test", domain=domain, tol=1e-6)
    m0 = np.concatenate([rng.standard_normal(200), [0.0, -0.0, np.nan, 1e-6, -1e-6, 2e-6, 1.0, np.inf]])
    m1 = np.concatenate([rng.standard_normal(200), [1.0, -1.0, 1.0, 1e-6, 1e-6, -2e-6, np.nan, -np.inf]])
    inside = ~(m1 > ss.tol) if domain else ~(np.abs(m1) > ss.tol)
    expected = inside | (np.sign(m0) * np.sign(m1) < 0)
    assert np.array_equal(ss.crossed_margins(m0, m1), expected)
    active = rng.random(len(m0)) < 0.7
    out = np.empty(len(m0), dtype=bool)
    assert ss.crossed_where(m0, m1, active, out) == int((expected & active).sum())
    assert np.array_equal(out, expected & active)


def _loop_hold(last_command: np.ndarray, U: np.ndarray) -> None:
    for i, r in enumerate(last_command):
        U[i, r + 1:] = U[i, r] if r >= 0 else 0.0


def _loop_zero(last_command: np.ndarray, arr: np.ndarray) -> None:
    for i, r in enumerate(last_command):
        arr[i, r + 1:] = 0.0


@pytest.mark.parametrize("seed", range(6))
def test_holding_and_zeroing_are_the_run_by_run_loop_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    n, k = int(rng.integers(1, 9)), int(rng.integers(0, 7))
    led = RunLedger(n, k)
    for i in np.flatnonzero(rng.random(n) < [0.0, 0.3, 0.7, 1.0, 0.5, 0.5][seed]):
        led.stop(int(i), int(rng.integers(0, k + 1)), "diverged", "x", keep_command=bool(rng.integers(2)))
    for shape in ((n, k + 1), (n, k + 1, 3), (n, k + 1, 2, 2)):
        U = rng.standard_normal(shape)
        U[rng.random(shape) < 0.1] = -0.0
        for method, loop in ((led.hold_last_command, _loop_hold), (led.zero_after_last_command, _loop_zero)):
            got, expect = U.copy(), U.copy()
            method(got)
            loop(led.last_command, expect)
            assert got.tobytes() == expect.tobytes()
