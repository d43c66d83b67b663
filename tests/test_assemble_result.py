"""assemble_result (verdicts and metrics of a batch, grouped by stop row) against the per-run loop it
replaces, kept here as the reference: every array, metric, type and reason the same, bit for bit."""

from __future__ import annotations

import math
import struct
import warnings
from typing import Any, Mapping, Sequence

import numpy as np
import pytest

from nh_mujoco.controllers import make_controller
from nh_mujoco.controllers.base import Controller
from nh_mujoco.controllers.goal import in_goal_frame
from nh_mujoco.ideal import SimOptions, classify, simulate
from nh_mujoco.ideal.sim import assemble_result, final_window_max, verdict_error, verdict_terms
from nh_mujoco.kinematics import Model

# --- the reference: the per-run loop, as it was before assemble_result grouped the runs -----------

_REF_PART_WORDS = {"position": ("position error [m]", "position [m]"),
                   "angle": ("every angle error [rad]", "angle [rad]"),
                   "state": ("|q - q*|", "|q - q*|")}


def ref_final_window_max(err: np.ndarray, t: np.ndarray, opt: SimOptions) -> float:
    window_start = t[-1] - opt.final_window * opt.t_final
    return float(np.max(err[t >= window_start - 1e-12]))


def ref_classify(err: np.ndarray, t: np.ndarray, opt: SimOptions) -> tuple[str, float, float]:
    t_end = t[-1]
    window_start = t_end - opt.final_window * opt.t_final
    wmax = ref_final_window_max(err, t, opt)
    above = np.flatnonzero(err > opt.tol)
    if above.size == 0:
        settle = float(t[0])
    elif above[-1] + 1 < len(t):
        settle = float(t[above[-1] + 1])
    else:
        settle = math.nan
    if not math.isnan(settle) and settle <= window_start + 1e-12:
        return "converged", settle, wmax
    if wmax <= opt.practical_radius:
        return "practical", math.nan, wmax
    return "not_converged", math.nan, wmax


def ref_reason(model: Model, status: str, opt: SimOptions, settle: float, wmax: float, final: float) -> str:
    terms = verdict_terms(model)
    if status == "converged":
        return f"{terms} <= tol={opt.tol:g} from t={settle:.4g} s on"
    if status == "practical":
        return (f"{terms} <= {wmax:.3g} over the final window "
                f"(tol={opt.tol:g}, practical_radius={opt.practical_radius:g})")
    parts = [_REF_PART_WORDS[p][1] for p in model.error_part_names]
    largest = parts[0] if len(parts) == 1 else f"largest error ({' or '.join(parts)})"
    return f"{largest} = {final:.3g} at the end; max {wmax:.3g} over the final window"


def ref_assemble(ctrl: Controller, opt: SimOptions, t: np.ndarray, Q: np.ndarray, U: np.ndarray,
                 stop: np.ndarray, status: np.ndarray, reason: list[str], *,
                 extra_metrics: Mapping[str, Sequence[Any]] | None = None) -> list[dict[str, Any]]:
    """The metrics of the old loop; ``status`` and ``reason`` are filled in place."""
    model = ctrl.model
    goal = ctrl.goal_state()
    info = ctrl.run_info()
    metrics: list[dict[str, Any]] = []
    for i in range(len(Q)):
        j = int(stop[i])
        err_vec = model.state_error(Q[i, : j + 1], goal)
        err = np.linalg.norm(err_vec, axis=1)
        verr, parts = verdict_error(model, err_vec)
        if status[i] == "":
            status[i], settle, wmax = ref_classify(verr, t[: j + 1], opt)
            reason[i] = ref_reason(model, str(status[i]), opt, settle, wmax, float(verr[-1]))
            part_wmax = {p: ref_final_window_max(e, t[: j + 1], opt) for p, e in parts.items()}
        else:
            settle, wmax = math.nan, math.nan
            part_wmax = {p: math.nan for p in parts}
        u_seen = U[i, : max(j, 1)]
        peak_state = {name: float(np.max(np.abs(Q[i, : j + 1, c]))) for c, name in enumerate(model.state_names)}
        met: dict[str, Any] = {
            "final_error_norm": float(err[-1]),
            "final_error": {name: float(err_vec[-1, c]) for c, name in enumerate(model.state_names)},
            "settling_time": settle,
            "final_window_max_error": wmax,
            **{f"final_{p}_error": float(e[-1]) for p, e in parts.items()},
            **{f"final_window_max_{p}_error": v for p, v in part_wmax.items()},
            "peak_abs_input": {name: float(np.max(np.abs(u_seen[:, c]))) for c, name in enumerate(model.input_names)},
            "peak_abs_state": peak_state,
            "t_stop": float(t[j]),
        }
        if model.steering_states:
            met["peak_abs_steering"] = {s: peak_state[s] for s in model.steering_states}
        for key, arr in info.items():
            met[key] = float(np.asarray(arr)[i])
        for key, vals in (extra_metrics or {}).items():
            met[key] = vals[i]
        metrics.append(met)
    return metrics


# --- comparison ---------------------------------------------------------------------------------

def same(a: Any, b: Any, where: str = "") -> None:
    """``a`` and ``b`` equal in type, keys (and their order) and value; floats bit for bit."""
    assert type(a) is type(b), f"{where}: {type(a).__name__} != {type(b).__name__}"
    if isinstance(a, dict):
        assert list(a) == list(b), f"{where}: keys {list(a)} != {list(b)}"
        for key in a:
            same(a[key], b[key], f"{where}.{key}")
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b), f"{where}: {len(a)} != {len(b)} items"
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            same(x, y, f"{where}[{k}]")
    elif isinstance(a, float):
        assert struct.pack("<d", a) == struct.pack("<d", b), f"{where}: {a!r} != {b!r}"
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, where
        assert a.tobytes() == b.tobytes(), where
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def check(ctrl: Controller, opt: SimOptions, t: np.ndarray, Q: np.ndarray, U: np.ndarray, stop: np.ndarray,
          status: Sequence[str], reason: Sequence[str], *, extra: dict[str, np.ndarray] | None = None,
          extra_metrics: dict[str, list[Any]] | None = None) -> None:
    """assemble_result equals the reference on these inputs (both given their own copies)."""
    ref_status, ref_reason_ = np.array(list(status), dtype=object), list(reason)
    new_status, new_reason = np.array(list(status), dtype=object), list(reason)
    Q0, U0 = Q.copy(), U.copy()
    expected = ref_assemble(ctrl, opt, t, Q.copy(), U.copy(), stop.copy(), ref_status, ref_reason_,
                            extra_metrics=extra_metrics)
    res = assemble_result(ctrl, opt, t, Q, U, stop, new_status, new_reason, extra=extra,
                          extra_metrics=extra_metrics)
    assert res.q is Q and res.u is U and res.t is t and res.stop_index is stop
    same(Q, Q0, "Q unchanged")
    same(U, U0, "U unchanged")
    same(res.status, ref_status.astype(str), "status")
    assert res.stop_reason == ref_reason_ and res.stop_reason is new_reason
    assert len(res.metrics) == len(expected)
    for i, (got, exp) in enumerate(zip(res.metrics, expected, strict=True)):
        same(got, exp, f"run {i}")
    assert list(res.extra) == list(extra or {})
    for key, arr in (extra or {}).items():
        assert res.extra[key] is arr


# --- batches ------------------------------------------------------------------------------------

class WithInfo(Controller):
    """A car 'law' with per-run values of several dtypes in run_info (test helper, not registered)."""

    name, vehicle = "_with_info", "car"

    def output(self, t, q, xi):
        return np.zeros((len(q), self.model.m))

    def run_info(self):
        n = self.n_runs
        return {"switch_time": np.where(np.arange(n) % 3 == 0, np.nan, 0.01 * np.arange(n)),
                "count": np.arange(n, dtype=np.int64) * 7, "flag": np.arange(n) % 2 == 0}


LAWS = [("homogeneous_tv", "car"), ("aicardi", "unicycle"), ("sstsmc", "car_trailer"), ("astolfi", "firetruck"),
        ("smc", "example31"), ("backstepping", "backstep310"), ("adaptive_backstepping", "endi"),
        ("adaptive_backstepping", "rigid_body"), ("aismc", "unicycle")]


def controller(law: str, vehicle: str, n_runs: int) -> Controller:
    if law == "with_info":
        ctrl: Controller = WithInfo()
        ctrl.n_runs = n_runs   # type: ignore[attr-defined]
        return ctrl
    if law == "goal":
        return in_goal_frame(make_controller("aicardi", "unicycle"), (2.0, -1.0, 0.5))
    return make_controller(law, vehicle)


def batch(model: Model, n_runs: int, K: int, seed: int, *, nan_rows: bool) -> dict[str, Any]:
    """Random states (angles beyond +-pi, some runs settling), stops at shared and single rows, statuses
    pre-filled for stopped runs (one of them at the last row), garbage after each stop."""
    rng = np.random.default_rng(seed)
    n, m = model.n, model.m
    t = np.arange(K + 1) * 0.01
    decay = np.exp(-rng.uniform(0.0, 12.0, (n_runs, 1, 1)) * t[None, :, None] / t[-1])
    Q = rng.normal(0.0, 2.0, (n_runs, K + 1, n)) * decay + rng.normal(0.0, 1e-3, (n_runs, K + 1, n))
    Q[:, :, rng.integers(n)] *= 3.0
    U = rng.normal(0.0, 3.0, (n_runs, K + 1, m))
    stop = np.full(n_runs, K)
    status = [""] * n_runs
    reason = [""] * n_runs
    for i in range(1, n_runs, 3):
        stop[i] = rng.choice([0, 1, 2, K // 2, K // 2, K - 1])
    stop[n_runs - 1] = K // 2                      # a run stopped early and not classified yet
    for i in range(1, n_runs - 1):
        if stop[i] < K or i % 7 == 0:              # one run stopped at the last row: "singular" at K
            status[i] = "singular" if i % 2 else "diverged"
            reason[i] = f"stopped {i}"
    for i in range(n_runs):
        Q[i, stop[i] + 1:] = np.nan if i % 2 else 1e300
        U[i, max(stop[i], 1):] = np.nan if i % 2 else -1e300
    if nan_rows:
        Q[0, K // 3] = np.nan                       # NaN in the middle of a complete run
        Q[2, -1, 0] = np.nan                        # NaN in its last row
        Q[3, 1:, :] = np.inf * np.sign(Q[3, 1:, :])
        U[4, 0, 0] = np.nan
    return dict(t=t, Q=Q, U=U, stop=stop, status=status, reason=reason)


OPTS = [SimOptions(t_final=2.0, dt=0.01), SimOptions(t_final=2.0, dt=0.01, tol=0.5, practical_radius=2.0),
        SimOptions(t_final=2.0, dt=0.01, final_window=1.0, tol=1e-3, practical_radius=1e-2)]


@pytest.mark.parametrize("law,vehicle", LAWS + [("with_info", "car"), ("goal", "unicycle")])
@pytest.mark.parametrize("nan_rows", [False, True])
def test_assemble_result_is_the_per_run_loop(law, vehicle, nan_rows):
    for seed, opt in enumerate(OPTS):
        n_runs = 17 + seed
        ctrl = controller(law, vehicle, n_runs)
        b = batch(ctrl.model, n_runs, opt.n_samples, seed, nan_rows=nan_rows)
        ctrl.reset(np.zeros((n_runs, ctrl.model.n)) + 0.3, opt.dt)
        extra = {"col": np.arange(n_runs * (opt.n_samples + 1), dtype=float).reshape(n_runs, -1)}
        extra_metrics = {"steps": list(range(n_runs)), "d": [{"a": float(i)} for i in range(n_runs)]}
        with warnings.catch_warnings():
            if nan_rows:
                warnings.simplefilter("ignore")    # inf angles: the wrap warns, in both alike
            else:
                warnings.simplefilter("error")     # and nothing warns otherwise
            check(ctrl, opt, **b, extra=extra, extra_metrics=extra_metrics)
            check(ctrl, opt, **b)


@pytest.mark.parametrize("n_runs", [0, 1, 2])
def test_small_batches_and_a_single_period(n_runs):
    ctrl = make_controller("homogeneous_tv", "car")
    for K in (1, 2, 5):
        opt = SimOptions(t_final=0.01 * K, dt=0.01)
        b = batch(ctrl.model, max(n_runs, 1), K, K, nan_rows=False)
        b = {k: (v[:n_runs] if k != "t" else v) for k, v in b.items()}
        b["stop"] = np.asarray(b["stop"])
        check(ctrl, opt, **b)


def test_every_run_with_its_own_stop_row_and_all_stopped_at_the_same_row():
    ctrl = make_controller("sstsmc", "car")
    opt = SimOptions(t_final=1.0, dt=0.01)
    ctrl.reset(np.full((30, 4), 0.2), opt.dt)
    b = batch(ctrl.model, 30, opt.n_samples, 5, nan_rows=False)
    b["Q"][np.abs(b["Q"]) > 1e299] = 5.0            # the rows after the old stops are inside the new ones
    b["U"][np.abs(b["U"]) > 1e299] = -5.0
    b["stop"] = np.arange(30) * 3 + 1
    b["status"] = ["singular" if i % 4 == 0 else "" for i in range(30)]
    check(ctrl, opt, **b)
    b["stop"] = np.full(30, 40)
    check(ctrl, opt, **b)


class OpenLoopCar(Controller):
    """Each run its own constant command: steering into the singular set at different times, one run
    blowing up, one at rest (test helper, not registered)."""

    name, vehicle = "_open_loop_car", "car"
    commands = np.array([[0.1, 1.0], [0.1, 0.7], [0.1, 1.0], [1e9, 0.0], [0.0, 0.0], [0.2, 0.1]])

    def output(self, t, q, xi):
        return self.commands[: len(q)].copy()


@pytest.mark.parametrize("law,vehicle,q0,t_final", [
    ("homogeneous_tv", "car",
     [[1.0, 0.5, 0.2, 0.1], [0.5, -0.5, 1.3, 0.2], [-1.0, 1.0, 0.0, 0.0], [0.2, 0.0, 0.1, 1.5]], 10.0),
    ("aicardi", "unicycle", [[1.0, 1.0, 0.3], [-2.0, 0.5, 2.0], [0.0, 0.0, 0.01]], 3.0),
    ("sstsmc", "car", [[1.0, 0.5, 0.2, 0.1], [0.5, -0.5, 1.3, 0.2], [-1.0, 1.0, 1.5, 0.0]], 3.0),
    ("open_loop", "car", np.full((6, 4), 0.01), 3.0),
])
def test_simulated_batches(law, vehicle, q0, t_final):
    """On the raw arrays of real runs (stops from the loop itself: singular, diverged, complete)."""
    ctrl = OpenLoopCar() if law == "open_loop" else make_controller(law, vehicle)
    for opt in (SimOptions(t_final=t_final, dt=0.01),
                SimOptions(t_final=t_final, dt=0.01, tol=0.2, practical_radius=0.5)):
        res = simulate(ctrl, q0, options=opt)
        early = [s in ("singular", "diverged") for s in res.status]
        status = [str(s) if e else "" for s, e in zip(res.status, early, strict=True)]
        reason = [r if e else "" for r, e in zip(res.stop_reason, early, strict=True)]
        check(ctrl, opt, res.t, res.q.copy(), res.u.copy(), res.stop_index.copy(), status, reason)
        if law == "open_loop":
            assert list(res.status[:4]) == ["singular", "singular", "singular", "diverged"]
            assert len(set(res.stop_index.tolist())) == 4


def test_classify_and_final_window_max_are_the_reference():
    rng = np.random.default_rng(3)
    for opt in OPTS:
        t = np.arange(opt.n_samples + 1) * opt.dt
        for L in (1, 2, 50, len(t)):
            for _ in range(20):
                err = np.abs(rng.normal(0.0, 1.0, L)) * np.exp(-rng.uniform(0, 20) * t[:L])
                if rng.random() < 0.2:
                    err[rng.integers(L)] = np.nan
                same(classify(err, t[:L], opt), ref_classify(err, t[:L], opt))
                same(final_window_max(err, t[:L], opt), ref_final_window_max(err, t[:L], opt))


@pytest.mark.parametrize("n", range(1, 12))
def test_the_norm_over_the_last_axis_reduces_each_row_as_alone(n):
    """np.linalg.norm(axis=-1) of (G, L, n) (and of its last rows, a strided view) is, row by row, the
    norm of each run's own (L, n) block: the same numbers summed in the same order."""
    rng = np.random.default_rng(n)
    for L in (1, 2, 7, 8, 9, 17, 1001):
        for G in (1, 3, 64):
            a = rng.standard_normal((G, L, n)) * 10.0 ** rng.integers(-8, 8, (G, L, n))
            whole, last = np.linalg.norm(a, axis=-1), np.linalg.norm(a[:, -1], axis=-1)
            for g in range(G):
                alone = np.linalg.norm(a[g], axis=1)
                assert alone.tobytes() == whole[g].tobytes() and alone[-1:].tobytes() == last[g:g + 1].tobytes()
