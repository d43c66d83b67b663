"""What every law designed on the chained form shares: gains base, the law base class, registration.

Every chained-form law (chapter 6's SSTSMC, :mod:`nh_mujoco.controllers.sstsmc`, and the
literature baselines, :mod:`nh_mujoco.controllers.baselines_chained`) is designed on the
chained form (6.2)/(6.37) of its vehicle, ``nh_mujoco.kinematics.chained.CHAINED[vehicle]``:

    x1' = v1,   per chain (h, ..., e):  x_h' = v_k,  x_{i+1}' = x_i v1,

and is applied the same way: measure ``q``, compute ``x = to_chained(q)``, compute the chained
inputs ``v``, return ``u = inputs_from_chained(q, v)``.  A law is written once over
``ChainedForm.chains`` (one chain for unicycle / car / car_trailer, two for the firetruck);
the per-vehicle classes made by :func:`register_vehicles` only declare data (default gains,
chain lengths).

The goal is the physical origin, and every chained form maps it to the chained origin exactly
(``tests/test_chained.py::test_physical_origin_maps_to_chained_origin_exactly``), so the laws
act on ``x`` itself; :class:`ChainedLaw` refuses a vehicle whose goal does not map to 0.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import numpy as np

from nh_mujoco import errors
from nh_mujoco.controllers.base import Controller, register
from nh_mujoco.kinematics.base import Array, SingularSet
from nh_mujoco.kinematics.chained import ChainedForm, get_chained


@dataclasses.dataclass(frozen=True)
class ChainedGains:
    """Base of the gain sets of chained-form laws.

    Class data a per-vehicle subclass declares: ``owner`` (for messages) and
    ``chain_lengths`` (lengths of the chains of the vehicle's chained form, e.g.
    ``(3,)`` for the car, ``(3, 2)`` for the firetruck).  Per-chain tuples are fields
    whose names share a prefix: ``<prefix>`` for chain 1, ``<prefix>_b`` for chain 2.
    """

    owner: ClassVar[str] = "controller"
    chain_lengths: ClassVar[tuple[int, ...]] = ()

    def chain_fields(self, prefix: str) -> list[str]:
        """Names of the per-chain fields ``<prefix>``, ``<prefix>_b``, ... in chain order."""
        return [prefix] + [f"{prefix}_{c}" for c in "bcdefgh"[: len(self.chain_lengths) - 1]]

    def per_chain(self, prefix: str) -> tuple[tuple[float, ...], ...]:
        """The per-chain tuples ``(<prefix>, <prefix>_b, ...)`` in chain order."""
        return tuple(tuple(getattr(self, nm)) for nm in self.chain_fields(prefix))

    def check_lengths(self, prefix: str) -> None:
        """Each ``<prefix>`` tuple has one value per state of its chain."""
        for nm, length in zip(self.chain_fields(prefix), self.chain_lengths, strict=False):
            val = getattr(self, nm)
            if len(val) != length:
                raise errors.BadParameterError(
                    f"parameter {nm!r} of {self.owner} must have {length} values "
                    f"(one per state of its chain), got {len(val)}: {val!r}")


def require_hurwitz(owner: str, name: str, poly: tuple[float, ...]) -> None:
    """Raise :class:`BadParameterError` unless ``poly`` (highest power first) is Hurwitz."""
    coeffs = np.asarray(poly, dtype=float)
    if not (np.all(coeffs > 0) and coeffs[0] > 0):
        raise errors.BadParameterError(
            f"parameter {name!r} of {owner} must have positive coefficients (Hurwitz polynomial), got {poly!r}")
    roots = np.roots(coeffs)
    if roots.size and not np.all(roots.real < 0):
        raise errors.BadParameterError(
            f"parameter {name!r} of {owner} must define a Hurwitz polynomial; "
            f"{poly!r} has roots {np.round(roots, 4).tolist()}")


class ChainedLaw(Controller):
    """A law designed on the chained form: ``u = inputs_from_chained(q, v(t, to_chained(q), xi))``.

    Subclasses implement :meth:`chained_inputs` (and, if they have internal states,
    :meth:`chained_xi_rate`) on the chained state ``x`` (N, n); the goal is ``x = 0``.
    """

    Gains: ClassVar[type[ChainedGains]]
    gains: ChainedGains

    def __init__(self, gains: Any = None, model_params: Any = None) -> None:
        super().__init__(gains, model_params)
        self.form: ChainedForm = get_chained(self.vehicle)
        lengths = tuple(len(c) for c in self.form.chains)
        if lengths != self.Gains.chain_lengths:
            raise TypeError(f"{type(self).__name__}: gains declare chains {self.Gains.chain_lengths}, "
                            f"the chained form of {self.vehicle} has {lengths}")
        x_goal = self.form.to_chained(self.model.goal(self.model_params)[None, :], self.model_params)[0]
        if np.any(x_goal != 0.0):
            raise TypeError(f"{type(self).__name__}: the goal of {self.vehicle} has chained coordinates "
                            f"{x_goal.tolist()}, not 0; the chained form must map the goal to its origin")

    # -- coordinates ------------------------------------------------------------------------
    def chained(self, q: Array) -> Array:
        """Chained coordinates ``x`` (N, n) of the physical states ``q`` (N, n)."""
        return self.form.to_chained(np.atleast_2d(q), self.model_params)

    def chain_columns(self, x: Array) -> list[list[Array]]:
        """Per chain, its columns of ``x`` head first."""
        return [[x[:, i] for i in chain] for chain in self.form.chains]

    # -- the law ------------------------------------------------------------------------------
    def chained_inputs(self, t: float, x: Array, xi: Array) -> Array:
        raise NotImplementedError

    def chained_xi_rate(self, t: float, x: Array, xi: Array) -> Array:
        return np.zeros_like(xi)

    def output(self, t: float, q: Array, xi: Array) -> Array:
        q = np.atleast_2d(q)
        v = self.chained_inputs(t, self.chained(q), xi)
        return self.form.inputs_from_chained(q, v, self.model_params)

    def xi_rate(self, t: float, q: Array, xi: Array) -> Array:
        return self.chained_xi_rate(t, self.chained(q), xi)

    def singular_sets(self) -> tuple[SingularSet, ...]:
        return (self.form.singular,)


def register_vehicles(base: type[ChainedLaw],
                      table: dict[str, tuple[type[ChainedGains], str]]) -> dict[str, type[Controller]]:
    """Register one data-only subclass of ``base`` per vehicle; ``table[vehicle] = (Gains, title)``.

    The subclasses declare nothing but ``vehicle``, ``Gains`` and ``title``: the law is
    ``base``'s.  Returns ``{vehicle: class}``.
    """
    out: dict[str, type[Controller]] = {}
    for vehicle, (gains, title) in table.items():
        name = base.__name__.removesuffix("Controller") + vehicle.title().replace("_", "")
        attrs = {"vehicle": vehicle, "Gains": gains, "title": title, "__module__": base.__module__,
                 "__doc__": f"{base.__name__} on the {vehicle}: {title}."}
        out[vehicle] = register(type(name, (base,), attrs))
    return out
