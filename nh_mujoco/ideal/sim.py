"""The ideal kinematic closed loop: the reference every physics run is compared with.

Sampled-data mode (default): the controller runs every ``dt`` seconds on the
measured state (zero-order hold); between samples the plant is integrated with
``substeps`` classical RK4 steps.  Continuous mode (``mode="continuous"``, smooth
laws only): plant and controller states are integrated together by
``scipy.integrate.solve_ivp`` as a cross-check of the sampled loop.

Every run of a batch is independent: it stops on its own (``diverged``,
``singular``) and is classified at the end (``converged``, ``practical``,
``not_converged``); see :func:`classify`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from nh_mujoco import errors
from nh_mujoco.controllers.base import Controller
from nh_mujoco.ideal.ledger import RunLedger
from nh_mujoco.kinematics import Model, SingularSet
from nh_mujoco.progress import PERIOD_BLOCK, PeriodCallback

STATUSES = ("converged", "practical", "not_converged", "singular", "diverged")
MAX_SAMPLES = 1e7   # control periods per run (memory: (N, K+1, n) floats)


@dataclasses.dataclass(frozen=True)
class SimOptions:
    """Options of an ideal run.

    Attributes:
      t_final: horizon [s], > 0.
      dt: control period [s], > 0 and <= t_final.
      substeps: RK4 steps of the plant per control period (>= 1).
      tol: ``converged`` when the position error [m] and every angle error [rad, wrapped] (a
        plant's: ``|q - q*|``) stay <= tol (:func:`verdict_error`).
      practical_radius: ``practical`` when not converged but those errors stay
        <= practical_radius over the final window.
      final_window: fraction of the horizon judged for ``practical`` (and held
        for ``converged``: the error must be <= tol over at least this window).
      blowup: ``diverged`` when any ``|q_i|`` exceeds it (or is not finite).
      mode: ``"sampled"`` or ``"continuous"``.
    """

    t_final: float = 20.0
    dt: float = 0.01
    substeps: int = 4
    tol: float = 1e-2
    practical_radius: float = 0.1
    final_window: float = 0.2
    blowup: float = 1e6
    mode: str = "sampled"

    def validate(self) -> None:
        for name in ("t_final", "dt", "tol", "practical_radius", "blowup"):
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and math.isfinite(val)):
                raise errors.NonFiniteError(f"{name} must be a finite number, got {val!r}")
            if not val > 0:
                raise errors.BadParameterError(f"{name} must be > 0, got {val!r}")
        if self.dt > self.t_final:
            raise errors.BadParameterError(f"dt must be <= t_final ({self.t_final!r}), got {self.dt!r}")
        ratio = self.t_final / self.dt
        if ratio > MAX_SAMPLES:
            raise errors.BadParameterError(
                f"t_final / dt must be at most {MAX_SAMPLES:.0e} control periods, got {ratio:.3g} "
                f"(t_final={self.t_final!r}, dt={self.dt!r})")
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise errors.BadParameterError(
                f"t_final ({self.t_final!r}) must be an integer multiple of dt ({self.dt!r}); "
                f"t_final / dt = {ratio:.12g}")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise errors.BadParameterError(f"substeps must be an integer >= 1, got {self.substeps!r}")
        if not 0 < self.final_window <= 1:
            raise errors.BadParameterError(f"final_window must be in (0, 1], got {self.final_window!r}")
        if self.mode not in ("sampled", "continuous"):
            raise errors.BadParameterError(f"mode must be 'sampled' or 'continuous', got {self.mode!r}")

    @classmethod
    def from_kwargs(cls, *, exclude: tuple[str, ...] = (), kind: str = "simulation option",
                    **kwargs: Any) -> "SimOptions":
        """Options from keyword arguments; an unknown (or excluded) name raises, listing the allowed ones."""
        fields = {f.name for f in dataclasses.fields(cls)} - set(exclude)
        for key in kwargs:
            if key not in fields:
                raise errors.unknown_name(kind, key, fields)
        return cls(**kwargs)

    @property
    def n_samples(self) -> int:
        return int(round(self.t_final / self.dt))


@dataclasses.dataclass
class RunResult:
    """One run: its trajectory up to the stop and its verdict.

    ``u[k]`` is the command held over ``[t[k], t[k+1])``; the last row repeats the
    last command applied.
    """

    model: Model
    t: np.ndarray
    q: np.ndarray
    u: np.ndarray
    status: str
    stop_reason: str
    t_stop: float
    metrics: dict[str, Any]
    extra: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)   # {name: (K,)}


@dataclasses.dataclass
class BatchResult:
    """N runs on a common time grid; rows after a run's stop repeat its last state."""

    model: Model
    options: SimOptions
    t: np.ndarray            # (K+1,)
    q: np.ndarray            # (N, K+1, n)
    u: np.ndarray            # (N, K+1, m)
    stop_index: np.ndarray   # (N,) last valid row
    status: np.ndarray       # (N,) str
    stop_reason: list[str]
    metrics: list[dict[str, Any]]
    extra: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)   # {name: (N, K+1)}

    def __len__(self) -> int:
        return len(self.status)

    def run(self, i: int) -> RunResult:
        j = int(self.stop_index[i]) + 1
        return RunResult(self.model, self.t[:j], self.q[i, :j], self.u[i, :j], str(self.status[i]),
                         self.stop_reason[i], float(self.t[j - 1]), self.metrics[i],
                         {k: v[i, :j] for k, v in self.extra.items()})


def check_q0(model: Model, q0: Any) -> np.ndarray:
    """``q0`` as a finite ``(N, n)`` float array, or a typed error naming the problem."""
    try:
        arr = np.asarray(q0, dtype=float)
    except (TypeError, ValueError):
        raise errors.BadParameterError(f"q0 must be numbers, got {q0!r}") from None
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != model.n:
        raise errors.BadShapeError(
            f"q0 for {model.name} must have {model.n} values ({', '.join(model.state_names)}), "
            f"got shape {np.shape(q0)}")
    if not np.all(np.isfinite(arr)):
        bad = float(arr[~np.isfinite(arr)][0])
        raise errors.NonFiniteError(f"q0 must be finite, got {bad!r} in {arr.tolist()}")
    return arr


def check_not_singular(ctrl: Controller, q0: np.ndarray) -> None:
    for ss in singular_sets_of(ctrl):
        inside = ss.inside(q0, ctrl.model_params)
        if np.any(inside):
            i = int(np.argmax(inside))
            raise errors.SingularStateError(
                f"q0 = {q0[i].tolist()} is in the singular set {ss.name!r} of {ctrl.name} on "
                f"{ctrl.model.name}: {ss.description}")


def singular_sets_of(ctrl: Controller) -> tuple[SingularSet, ...]:
    """The model's own singular sets and those of the maps the law uses."""
    return tuple(ctrl.model.singular_sets.values()) + tuple(ctrl.singular_sets())


def _rk4(model: Model, params: Any, t: float, q: np.ndarray, u: np.ndarray, h: float, n: int) -> np.ndarray:
    f = model.rhs
    for i in range(n):
        ti = t + i * h
        k1 = f(ti, q, u, params)
        k2 = f(ti + 0.5 * h, q + 0.5 * h * k1, u, params)
        k3 = f(ti + 0.5 * h, q + 0.5 * h * k2, u, params)
        k4 = f(ti + h, q + h * k3, u, params)
        q = q + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return q


def simulate(ctrl: Controller, q0: Any, *, options: SimOptions | None = None,
             progress: PeriodCallback | None = None, **kwargs: Any) -> BatchResult:
    """Closed loop of ``ctrl`` on its ideal model from ``q0`` ((n,) or (N, n), physical order).

    Keyword arguments are :class:`SimOptions` fields (``t_final``, ``dt``, ...). ``progress``: called
    with the number of control periods done every :data:`~nh_mujoco.progress.PERIOD_BLOCK` periods
    (sampled mode; a :class:`~nh_mujoco.progress.Progress`'s ``update``).
    Raises typed errors (subclasses of ``ValueError``) for bad input, including a
    ``q0`` inside a singular set of the model or of a map the law uses.
    """
    if options is None:
        options = SimOptions.from_kwargs(**kwargs)
    elif kwargs:
        options = dataclasses.replace(options, **kwargs)
    options.validate()
    model = ctrl.model
    q0 = check_q0(model, q0)
    check_not_singular(ctrl, q0)
    if np.any(np.abs(q0) > options.blowup):
        raise errors.BadParameterError(
            f"q0 = {q0[np.argmax(np.any(np.abs(q0) > options.blowup, axis=1))].tolist()} exceeds the "
            f"divergence bound blowup = {options.blowup:g}")
    if options.mode == "continuous":
        if not ctrl.smooth:
            raise errors.BadParameterError(
                f"mode 'continuous' needs a smooth law; {ctrl.name!r} is discontinuous "
                f"(use mode 'sampled')")
        return _simulate_continuous(ctrl, q0, options)
    return _simulate_sampled(ctrl, q0, options, progress)


def _simulate_sampled(ctrl: Controller, q0: np.ndarray, opt: SimOptions,
                      progress: PeriodCallback | None = None) -> BatchResult:
    model, params = ctrl.model, ctrl.model_params
    N, K = len(q0), opt.n_samples
    t = np.arange(K + 1) * opt.dt
    Q = np.empty((N, K + 1, model.n))
    U = np.zeros((N, K + 1, model.m))
    Q[:, 0] = q0
    ledger = RunLedger(N, K)
    sets = singular_sets_of(ctrl)
    ctrl.reset(q0, opt.dt)
    q = q0.copy()
    h = opt.dt / opt.substeps
    with np.errstate(all="ignore"):
        for k in range(K):
            if progress is not None and k and k % PERIOD_BLOCK == 0:
                progress(PERIOD_BLOCK)
            u = ctrl.step(t[k], q)
            U[:, k] = u
            q_next = _rk4(model, params, t[k], q, u, h, opt.substeps)
            bad_u = ledger.active & ~np.isfinite(u).all(axis=1)
            if bad_u.any():
                ledger.stop(bad_u, k, "diverged", f"non-finite input at t={t[k]:.6g}")
            bad_q = ledger.active & ~(np.abs(q_next) <= opt.blowup).all(axis=1)   # NaN fails <= too
            if bad_q.any():   # the command that blew it up is kept
                ledger.stop(bad_q, k, "diverged", f"state non-finite or beyond {opt.blowup:g} at t={t[k + 1]:.6g}",
                            keep_command=True)
            still = ledger.active.copy()   # the runs whose step is valid: row k+1 is q_next
            ledger.mark_singular(sets, params, q, q_next, k + 1, t[k + 1])
            # stopped runs hold their last valid state
            q = q_next if ledger.all_active else np.where(still[:, None], q_next, q)
            Q[:, k + 1] = q
            if not ledger.any_active():
                Q[:, k + 2:] = q[:, None]
                break
    ledger.hold_last_command(U)
    return assemble_result(ctrl, opt, t, Q, U, ledger.stop_index, ledger.status, ledger.reason)


def _simulate_continuous(ctrl: Controller, q0: np.ndarray, opt: SimOptions) -> BatchResult:
    model, params = ctrl.model, ctrl.model_params
    N, K = len(q0), opt.n_samples
    t = np.arange(K + 1) * opt.dt
    ctrl.reset(q0, opt.dt)
    xi0 = ctrl.xi
    assert xi0 is not None   # set by reset
    n, k_xi = model.n, xi0.shape[1]

    def rhs(tt: float, y: np.ndarray) -> np.ndarray:
        q = y[None, :n]
        xi = y[None, n:]
        u = ctrl.output(tt, q, xi)
        return np.concatenate([model.rhs(tt, q, u, params)[0], ctrl.xi_rate(tt, q, xi)[0]])

    # one solve per run: a shared adaptive step would couple the runs of a batch
    Q = np.full((N, K + 1, n), np.nan)
    XI = np.full((N, K + 1, k_xi), np.nan)
    messages, m_ok, t_end = [], np.zeros(N, dtype=int), np.zeros(N)
    with np.errstate(all="ignore"):
        for i in range(N):
            sol = solve_ivp(rhs, (0.0, t[-1]), np.concatenate([q0[i], xi0[i]]), t_eval=t,
                            rtol=1e-10, atol=1e-12, method="DOP853")
            m_ok[i], t_end[i] = sol.y.shape[1], sol.t[-1] if sol.t.size else 0.0
            Q[i, : m_ok[i]] = sol.y[:n].T
            XI[i, : m_ok[i]] = sol.y[n:].T
            messages.append(sol.message)
    U = np.zeros((N, K + 1, model.m))
    ledger = RunLedger(N, K)
    sets = singular_sets_of(ctrl)
    with np.errstate(all="ignore"):
        for k in range(K + 1):
            U[:, k] = ctrl.output(t[k], Q[:, k], XI[:, k])
        for i in range(N):
            ok = np.all(np.isfinite(Q[i]) & (np.abs(Q[i]) <= opt.blowup), axis=1)
            last, status, reason = K, "", ""
            if not ok.all():
                last = int(np.argmin(ok)) - 1
                status = "diverged"
                reason = (f"solver stopped at t={t_end[i]:.6g}: {messages[i]}" if last + 1 >= m_ok[i]
                          else f"state non-finite or beyond {opt.blowup:g} at t={t[last + 1]:.6g}")
            for ss in sets:   # the earliest singular set crossed before the divergence stops the run
                hit = np.flatnonzero(ss.crossed(Q[i, :last], Q[i, 1:last + 1], params)) if last > 0 else np.zeros(0)
                if len(hit) and hit[0] + 1 <= last:
                    last = int(hit[0]) + 1
                    status = "singular"
                    reason = f"entered singular set {ss.name!r} ({ss.description}) at t={t[last]:.6g}"
            j = max(last, 0)
            if status:
                ledger.stop(i, j, status, reason)   # the command of row j-1 is the last applied
            Q[i, j + 1:] = Q[i, j]
    ledger.hold_last_command(U)
    return assemble_result(ctrl, opt, t, Q, U, ledger.stop_index, ledger.status, ledger.reason)


def classify(err: np.ndarray, t: np.ndarray, opt: SimOptions) -> tuple[str, float, float]:
    """Verdict of one complete run from its error ``err(t)``.

    ``err`` is the verdict error of :func:`verdict_error` (the largest of the error's parts: position
    [m], angles [rad], a plant's state norm), or any other norm judged the same way.  Returns
    ``(status, settling_time, final_window_max)``: ``converged`` if the error is <= tol from the
    settling time on and that lasts at least the final window; ``practical`` if not, but the error
    stays <= practical_radius over the final window; else ``not_converged``.  The settling time is NaN
    unless converged.
    """
    return classify_rows(np.asarray(err)[None], t, opt)[0]


def classify_rows(err: np.ndarray, t: np.ndarray, opt: SimOptions) -> list[tuple[str, float, float]]:
    """:func:`classify` of each row of ``err`` (G, L), the errors of G runs on the same times ``t`` (L,)."""
    window_start = t[-1] - opt.final_window * opt.t_final
    wmax = final_window_max_rows(err, t, opt)
    above = err > opt.tol
    settled_from: list[int] = (len(t) - np.argmax(above[:, ::-1], axis=1)).tolist()   # after the last above tol
    ever_above: list[bool] = np.asarray(above.any(axis=1)).tolist()
    verdicts: list[tuple[str, float, float]] = []
    for w, any_above, k in zip(wmax, ever_above, settled_from, strict=True):
        if not any_above:
            settle = float(t[0])
        elif k < len(t):
            settle = float(t[k])
        else:
            settle = math.nan
        # a settling time only means something when the run stays settled: NaN otherwise
        if not math.isnan(settle) and settle <= window_start + 1e-12:
            verdicts.append(("converged", settle, w))
        elif w <= opt.practical_radius:
            verdicts.append(("practical", math.nan, w))
        else:
            verdicts.append(("not_converged", math.nan, w))
    return verdicts


def final_window_max(err: np.ndarray, t: np.ndarray, opt: SimOptions) -> float:
    """Largest ``err`` over the final window (the last ``final_window * t_final`` of the run)."""
    return final_window_max_rows(np.asarray(err)[None], t, opt)[0]


def final_window_max_rows(err: np.ndarray, t: np.ndarray, opt: SimOptions) -> list[float]:
    """:func:`final_window_max` of each row of ``err`` (G, L), on the same times ``t`` (L,)."""
    window_start = t[-1] - opt.final_window * opt.t_final
    top: list[float] = np.asarray(np.max(err[:, t >= window_start - 1e-12], axis=1), dtype=float).tolist()
    return top


def verdict_error(model: Model, err_vec: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``(verdict error, parts)`` of state errors ``err_vec`` (..., n): the parts of
    :meth:`~nh_mujoco.kinematics.Model.error_parts` (position [m], angle [rad], a plant's state norm)
    and their largest at each sample, which :func:`classify` judges: ``converged`` then means that the
    position error <= tol *and* every angle error <= tol (docs/thesis_results.md)."""
    parts = model.error_parts(err_vec)
    largest, *others = parts.values()
    for part in others:   # the values of np.max(np.stack(parts), axis=0), NaN included
        largest = np.maximum(largest, part)
    return largest, parts


_PART_WORDS = {"position": ("position error [m]", "position [m]"),
               "angle": ("every angle error [rad]", "angle [rad]"),
               "state": ("|q - q*|", "|q - q*|")}
"""Each part of the verdict error in words: (what is bounded, the short name)."""


def verdict_terms(model: Model) -> str:
    """What the verdict bounds, in words: e.g. ``position error [m] and every angle error [rad]``."""
    return " and ".join(_PART_WORDS[p][0] for p in model.error_part_names)


def verdict_rule(opt: SimOptions | None = None) -> str:
    """The verdicts ``converged`` / ``practical`` in words, with the bounds of ``opt`` (default options),
    for the headers of the generated tables."""
    opt = SimOptions() if opt is None else opt
    window = f"{opt.final_window:.0%}".replace("%", " %")
    return (f"`converged` = the position error hypot(x, y) ≤ {opt.tol:g} m **and** every angle error "
            f"(headings, hitch and steering angles; wrapped) ≤ {opt.tol:g} rad — for a plant without "
            f"position or angles, ‖q−q*‖ ≤ {opt.tol:g} — from the settling time on, for at least the final "
            f"{window} of the horizon; `practical` = not converged but each ≤ {opt.practical_radius:g} over "
            f"the final {window}")


def _reason(words: tuple[str, str], status: str, opt: SimOptions, settle: float, wmax: float, final: float) -> str:
    """Why a complete run got ``status``; ``words``: :func:`_verdict_words` of its model."""
    terms, largest = words
    if status == "converged":
        return f"{terms} <= tol={opt.tol:g} from t={settle:.4g} s on"
    if status == "practical":
        return (f"{terms} <= {wmax:.3g} over the final window "
                f"(tol={opt.tol:g}, practical_radius={opt.practical_radius:g})")
    return f"{largest} = {final:.3g} at the end; max {wmax:.3g} over the final window"


def _verdict_words(model: Model) -> tuple[str, str]:
    """What the verdict of ``model`` bounds (:func:`verdict_terms`) and the name of its largest error."""
    parts = [_PART_WORDS[p][1] for p in model.error_part_names]
    largest = parts[0] if len(parts) == 1 else f"largest error ({' or '.join(parts)})"
    return verdict_terms(model), largest


_Verdict = tuple[str, float, float, float]
"""A run's ``(status, settling time, final-window max, final verdict error)``."""


@dataclasses.dataclass(frozen=True)
class _Reduced:
    """The per-run values of G runs on the same times, as Python floats: one list of G per metric."""

    final_norm: list[float]
    final_error: list[list[float]]            # (G, n)
    final_parts: dict[str, list[float]]       # {"final_<part>_error": ...}
    window_parts: dict[str, list[float]]      # {"final_window_max_<part>_error": ...}, [] if none is judged
    verdicts: list[tuple[str, float, float]]  # classify_rows, [] if none is judged
    final_verr: list[float]
    peak_input: list[list[float]]             # (G, m)
    peak_state: list[list[float]]             # (G, n)


def _reduce_group(model: Model, opt: SimOptions, t: np.ndarray, q: np.ndarray, u_seen: np.ndarray,
                  goal: np.ndarray, judged: bool) -> _Reduced:
    """The values of G runs on the times ``t`` (L,): states ``q`` (G, L, n), the commands applied ``u_seen``
    (G, ., m); the verdicts and final-window maxima only if ``judged`` (some run is to be classified)."""
    err_vec = model.state_error(q, goal)
    verr, parts = verdict_error(model, err_vec)
    last = err_vec[:, -1]
    return _Reduced(
        final_norm=np.linalg.norm(last, axis=-1).tolist(),
        final_error=last.tolist(),
        final_parts={f"final_{p}_error": e[:, -1].tolist() for p, e in parts.items()},
        window_parts={f"final_window_max_{p}_error": final_window_max_rows(e, t, opt) if judged else []
                      for p, e in parts.items()},
        verdicts=classify_rows(verr, t, opt) if judged else [],
        final_verr=verr[:, -1].tolist(),
        peak_input=_peak_abs(u_seen),
        peak_state=_peak_abs(q))


def _peak_abs(x: np.ndarray) -> list[list[float]]:
    """``np.max(np.abs(x), axis=1)`` of ``x`` (G, L, c) as lists, each (g, c) reduced over its L
    values laid out in a row (the maximum of the same values: NaN if any is NaN)."""
    rows = np.empty((x.shape[0], x.shape[2], x.shape[1]))
    np.abs(x.transpose(0, 2, 1), out=rows)
    peak: list[list[float]] = rows.max(axis=-1).tolist()
    return peak


def _run_metrics(model: Model, r: _Reduced, g: int, judged: bool,
                 t_stop: float) -> tuple[dict[str, Any], _Verdict | None]:
    """The metrics of run ``g`` of ``r`` and, if it is ``judged``, its verdict (else NaN verdict metrics)."""
    verdict: _Verdict | None = (*r.verdicts[g], r.final_verr[g]) if judged else None
    settle, wmax = (verdict[1], verdict[2]) if verdict is not None else (math.nan, math.nan)
    peak_state = dict(zip(model.state_names, r.peak_state[g], strict=True))
    met: dict[str, Any] = {
        "final_error_norm": r.final_norm[g],
        "final_error": dict(zip(model.state_names, r.final_error[g], strict=True)),
        "settling_time": settle,
        "final_window_max_error": wmax,
        **{key: vals[g] for key, vals in r.final_parts.items()},
        **{key: vals[g] if judged else math.nan for key, vals in r.window_parts.items()},
        "peak_abs_input": dict(zip(model.input_names, r.peak_input[g], strict=True)),
        "peak_abs_state": peak_state,
        "t_stop": t_stop,
    }
    if model.steering_states:
        met["peak_abs_steering"] = {s: peak_state[s] for s in model.steering_states}
    return met, verdict


def assemble_result(ctrl: Controller, opt: SimOptions, t: np.ndarray, Q: np.ndarray, U: np.ndarray,
                    stop: np.ndarray, status: np.ndarray, reason: list[str], *,
                    extra: Mapping[str, np.ndarray] | None = None,
                    extra_metrics: Mapping[str, Sequence[Any]] | None = None) -> BatchResult:
    """Verdicts and metrics of a batch from its raw arrays (shared with the physics runner).

    ``Q`` (N, K+1, n) states, ``U`` (N, K+1, m) commands, ``stop`` (N,) last valid row,
    ``status``/``reason`` pre-filled for runs that stopped early ("" otherwise);
    ``extra``: further per-sample columns {name: (N, K+1)} written to the trajectory;
    ``extra_metrics``: per-run metrics {name: list of N values}.
    The runs that stopped at the same row are reduced together, each row of them as alone.
    """
    model = ctrl.model
    goal = ctrl.goal_state()
    info = {key: np.asarray(arr) for key, arr in ctrl.run_info().items()}
    words = _verdict_words(model)
    metrics: list[dict[str, Any]] = [{} for _ in range(len(Q))]
    for j in np.unique(stop).tolist():
        rows = np.flatnonzero(stop == j)
        every = len(rows) == len(Q)   # the usual case: no run stopped early
        q = Q[:, : j + 1] if every else Q[rows, : j + 1]
        u_seen = U[:, : max(j, 1)] if every else U[rows, : max(j, 1)]
        judge = [status[i] == "" for i in rows]
        reduced = _reduce_group(model, opt, t[: j + 1], q, u_seen, goal, any(judge))
        for g, i in enumerate(rows.tolist()):
            metrics[i], verdict = _run_metrics(model, reduced, g, judge[g], float(t[j]))
            if verdict is not None:
                status[i], settle, wmax, final = verdict
                reason[i] = _reason(words, str(status[i]), opt, settle, wmax, final)
    for i, met in enumerate(metrics):
        for key, arr in info.items():
            met[key] = float(arr[i])
        for key, vals in (extra_metrics or {}).items():
            met[key] = vals[i]
    return BatchResult(model, opt, t, Q, U, stop, status.astype(str), reason, metrics, dict(extra or {}))
