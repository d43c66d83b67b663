"""One law over a batch whose rows have their own gains: the rows split into groups, each run by its own
instance of the law (vectorised over its rows), so a row of the batch gets exactly the command the same
run alone would get.

    ctrl = grouped([make_controller("sstsmc", "car", gains={"k1": k}) for k in (2.0, 4.0)],
                   rows=[np.array([0, 2]), np.array([1])])
    ideal.simulate(ctrl, q0)                  # q0 (3, n): rows 0 and 2 with k1 = 2, row 1 with k1 = 4

Every member must be the same law on the same model parameters (the lengths are the model's, shared by
the batch); the law's internal state ``xi`` keeps its columns, split by rows.  For the sampled-data
loops (ideal and MuJoCo), which step the whole batch each period; the continuous mode, which solves
each run on its own, runs the members themselves (a grouped controller is not ``smooth``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers.base import Controller
from nh_mujoco.kinematics import SingularSet
from nh_mujoco.kinematics.base import Array, IntArray


class _Grouped(Controller):
    """The methods of a grouped controller (its class attributes are the law's: :func:`grouped`)."""

    members: tuple[Controller, ...]
    rows: tuple[IntArray, ...]

    def _split(self, *arrays: Array) -> list[tuple[Controller, IntArray, list[Array]]]:
        return [(c, r, [a[r] for a in arrays]) for c, r in zip(self.members, self.rows, strict=True)]

    def _n(self) -> int:
        return int(sum(len(r) for r in self.rows))

    def _gather(self, parts: list[tuple[IntArray, Array]], width: int) -> Array:
        out = np.empty((self._n(), width))
        for r, a in parts:
            out[r] = a
        return out

    def reset(self, q0: Array, dt: float, t0: float = 0.0) -> None:
        """Each member starts its rows (its own reset: period, start time and per-row state)."""
        q0 = np.atleast_2d(np.asarray(q0, dtype=float))
        self._check_rows(len(q0))
        for c, r in zip(self.members, self.rows, strict=True):
            c.reset(q0[r], dt, t0)
        self.dt, self.t0 = float(dt), float(t0)
        self.xi = self._gather([(r, np.asarray(c.xi, dtype=float).reshape(len(r), -1))
                                for c, r in zip(self.members, self.rows, strict=True)], len(self.xi_names))

    def initial_state(self, q0: Array) -> Array:
        self._check_rows(len(q0))
        return self._gather([(r, np.asarray(c.initial_state(q), dtype=float).reshape(len(r), -1))
                             for c, r, (q,) in self._split(q0)], len(self.xi_names))

    def output(self, t: float, q: Array, xi: Array) -> Array:
        return self._gather([(r, c.output(t, qq, x)) for c, r, (qq, x) in self._split(q, xi)], self.model.m)

    def xi_rate(self, t: float, q: Array, xi: Array) -> Array:
        return self._gather([(r, c.xi_rate(t, qq, x)) for c, r, (qq, x) in self._split(q, xi)], xi.shape[1])

    def update(self, t: float, q: Array, xi: Array, u: Array, dt: float) -> Array:
        return self._gather([(r, c.update(t, qq, x, uu, dt)) for c, r, (qq, x, uu) in self._split(q, xi, u)],
                            xi.shape[1])

    def singular_sets(self) -> tuple[SingularSet, ...]:
        """The law's singular sets, each row's margin computed by its own member (a margin may depend
        on the gains: each row is checked exactly as alone)."""
        per_member = [m.singular_sets() for m in self.members]
        return tuple(SingularSet(first.name, self._margin_of(j, per_member), first.description,
                                 domain=first.domain, tol=first.tol)
                     for j, first in enumerate(per_member[0]))

    def _margin_of(self, j: int, per_member: list[tuple[SingularSet, ...]]) -> Any:
        def margin(q: Array, params: Any) -> Array:
            q = np.atleast_2d(q)
            self._check_rows(len(q))
            out = np.empty(len(q))
            for sets, r in zip(per_member, self.rows, strict=True):
                out[r] = np.asarray(sets[j].margin(q[r], params), dtype=float)
            return out
        return margin

    def run_info(self) -> dict[str, Array]:
        infos = [(r, c.run_info()) for c, r in zip(self.members, self.rows, strict=True)]
        out: dict[str, Array] = {}
        for key in infos[0][1]:
            col = np.empty(self._n(), dtype=np.asarray(infos[0][1][key]).dtype)
            for r, info in infos:
                col[r] = info[key]
            out[key] = col
        return out

    def _check_rows(self, n: int) -> None:
        if n != self._n():
            raise errors.BadShapeError(f"grouped {self.name} on {self.vehicle} covers {self._n()} rows, got a "
                                       f"batch of {n}")

    def config(self) -> dict[str, Any]:
        return {**self.members[0].config(), "gains_per_group": [m.config()["gains"] for m in self.members],
                "rows_per_group": [r.tolist() for r in self.rows]}


def _set_signature(ctrl: Controller) -> list[tuple[str, str, bool, float]]:
    """What the members of a group must share of their singular sets (the margins may differ: each
    row's is its member's)."""
    return [(s.name, s.description, s.domain, s.tol) for s in ctrl.singular_sets()]


def grouped(members: Sequence[Controller], rows: Sequence[Any]) -> Controller:
    """A controller over a batch: row indices ``rows[g]`` are run by ``members[g]`` (same law, same
    model parameters; each row in exactly one group)."""
    if not members or len(members) != len(rows):
        raise errors.BadShapeError(f"grouped needs one row set per member, got {len(members)} members and "
                                   f"{len(rows)} row sets")
    first = members[0]
    law = type(first)
    for m in members:
        if type(m) is not law or m.model_params != first.model_params:
            raise errors.BadParameterError(f"grouped members must be one law ({law.__name__}) on one model; got "
                                           f"{type(m).__name__} with {m.model_params}")
        if _set_signature(m) != _set_signature(first):
            raise errors.BadParameterError(
                f"the singular sets of {law.__name__} (names, descriptions, domain, tolerance) depend on its "
                f"gains: {_set_signature(m)} vs {_set_signature(first)}; its rows cannot share a batch")
    idx = tuple(np.asarray(r, dtype=np.int64) for r in rows)
    every = np.sort(np.concatenate(idx)) if idx else np.zeros(0, dtype=np.int64)
    if not np.array_equal(every, np.arange(len(every))):
        raise errors.BadParameterError("grouped row sets must cover rows 0..N-1, each exactly once")
    cls: Any = type(f"Grouped{law.__name__}", (_Grouped,),
                    {"name": law.name, "vehicle": law.vehicle, "title": law.title, "Gains": law.Gains,
                     "xi_names": law.xi_names})
    ctrl: _Grouped = cls(gains=first.gains, model_params=first.model_params)
    ctrl.members, ctrl.rows = tuple(members), idx
    # the continuous mode solves each run on its own (one row at a time): run the members there
    ctrl.smooth = False
    return ctrl
