"""Stop bookkeeping of a batch of closed-loop runs, shared by the ideal and the physics loop.

    ledger = RunLedger(n_runs=N, n_periods=K)
    ledger.stop(bad_rows, k, "diverged", "state beyond 1e+06", keep_command=True)
    ledger.mark_singular(sets, params, q, q_next, k + 1, t[k + 1])
    ...
    ledger.hold_last_command(U)
    assemble_result(ctrl, opt, t, Q, U, ledger.stop_index, ledger.status, ledger.reason)

Every run of a batch stops on its own, once: the first stop of a run is the one recorded (its
status, row and reason); a later stop of the same run is ignored.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from nh_mujoco.kinematics import SingularSet


class RunLedger:
    """Per-run status, stop row, stop reason and last applied command of N runs over K periods.

    Attributes (arrays are changed in place by :meth:`stop`):
      status: (N,) object array; ``""`` while a run has not stopped, else ``"diverged"`` or
        ``"singular"`` (the verdict of a complete run is left to ``assemble_result``).
      reason: list of N strings, why each run stopped (``""`` if it did not).
      stop_index: (N,) last valid row of each run (K if it did not stop).
      last_command: (N,) row of the last command each run applied (K - 1 if it did not stop;
        -1 if it applied none).
      active: (N,) bool, the runs still going.
    """

    def __init__(self, n_runs: int, n_periods: int):
        self.n_periods = n_periods
        self.status = np.array([""] * n_runs, dtype=object)
        self.reason = [""] * n_runs
        self.stop_index = np.full(n_runs, n_periods)
        self.last_command = np.full(n_runs, n_periods - 1)
        self.active = np.ones(n_runs, dtype=bool)
        self.n_active = n_runs
        # margins of the singular sets at the last ``q_next`` given to mark_singular: the next
        # period's ``q`` is usually that very array, whose margins need not be computed again
        self._margins: tuple[np.ndarray | None, list[np.ndarray]] = (None, [])
        self._hit = np.empty(n_runs, dtype=bool)   # mark_singular's per-set buffer

    def __len__(self) -> int:
        return len(self.active)

    def any_active(self) -> bool:
        return self.n_active > 0

    @property
    def all_active(self) -> bool:
        """No run has stopped yet."""
        return self.n_active == len(self.active)

    def stop(self, rows: np.ndarray | Sequence[int] | int, row: int, status: str, reason: str, *,
             keep_command: bool = False) -> np.ndarray:
        """Stop the runs ``rows`` (a bool mask of N, or run indices) at ``row`` (their last valid
        row) with ``status`` and ``reason``. Their last command is that of period ``row - 1``, or of
        period ``row`` itself if ``keep_command`` (the command that was applied in the period that
        went wrong). Runs already stopped keep their first stop. Returns the indices newly stopped."""
        idx = np.asarray(rows)
        idx = np.flatnonzero(idx) if idx.dtype == bool else np.atleast_1d(idx).astype(int)
        new = idx[self.active[idx]]
        if new.size:
            self.status[new] = status
            self.stop_index[new] = row
            self.last_command[new] = row if keep_command else row - 1
            self.active[new] = False
            self.n_active -= len(new)
            for i in new:
                self.reason[i] = reason
        return new

    def mark_singular(self, sets: Sequence[SingularSet], params: Any, q: np.ndarray, q_next: np.ndarray,
                      row: int, t_row: float) -> np.ndarray:
        """Stop, as ``singular`` at ``row`` (time ``t_row``), every active run whose step
        ``q -> q_next`` entered or crossed one of ``sets`` (the first such set names the reason); the
        command of the step is kept. Returns the (N,) mask of the runs it stopped.

        ``q`` and ``q_next`` are not changed afterwards by the caller (the margins of ``q_next`` are
        kept, and reused when it comes back as the next call's ``q``)."""
        hit_any = np.zeros(len(q), dtype=bool)
        last, kept = self._margins
        before = kept if last is q and len(kept) == len(sets) else [ss.margin_of(q, params) for ss in sets]
        after = [ss.margin_of(q_next, params) for ss in sets]
        self._margins = (q_next, after)
        hit = self._hit
        if len(hit) != len(q):
            hit = self._hit = np.empty(len(q), dtype=bool)
        for ss, m0, m1 in zip(sets, before, after, strict=True):
            if ss.crossed_where(m0, m1, self.active, hit):
                self.stop(hit, row, "singular", f"entered singular set {ss.name!r} ({ss.description}) at t={t_row:.6g}")
                hit_any |= hit
        return hit_any

    def hold_last_command(self, U: np.ndarray) -> None:
        """Rows of ``U`` (N, K+1, ...) after each run's last applied command repeat it (0 if the run
        applied none), in place."""
        full = self._full_runs()
        last = self.n_periods - 1
        if full.any():
            U[full, last + 1:] = U[full, last][:, None]
        for i in np.flatnonzero(~full):
            r = self.last_command[i]
            U[i, r + 1:] = U[i, r] if r >= 0 else 0.0

    def zero_after_last_command(self, arr: np.ndarray) -> None:
        """Rows of ``arr`` (N, K+1, ...) after each run's last applied command set to 0, in place
        (per-period flags of periods that were not stepped)."""
        full = self._full_runs()
        arr[full, self.n_periods:] = 0.0
        for i in np.flatnonzero(~full):
            arr[i, self.last_command[i] + 1:] = 0.0

    def _full_runs(self) -> np.ndarray:
        """(N,) bool: the runs that applied a command in every period (none if there are no periods)."""
        return self.last_command == self.n_periods - 1 if self.n_periods > 0 else np.zeros(len(self), dtype=bool)

    def hold_after_stop(self, arr: np.ndarray) -> None:
        """Rows of ``arr`` (N, K+1, ...) after each stopped run's last valid row repeat it, in place."""
        for i in np.flatnonzero(self.stop_index < self.n_periods):
            j = self.stop_index[i]
            arr[i, j + 1:] = arr[i, j]
