"""Chained forms (6.2) of the vehicles: state maps and input maps, both directions.

Chained coordinates ``x = (x1, ..., xn)`` obey

    x1' = v1,   and for every chain (h, h+1, ..., e):  x_h' = v_k,  x_{i+1}' = x_i v1,

with one chain for unicycle / car / car_trailer (driven by v2) and two for the
firetruck (x2..x4 driven by v2, x5..x6 driven by v3).  Physical states and inputs
are in the vehicle's public order (``nh_mujoco.kinematics.vehicles``); the
thesis's own orderings are converted here, once.  The thesis sets every length to 1; the
maps here carry l, l0, l1, d explicitly and are exact for any positive values.  The car with
trailer is not converted in the thesis; its form (flat output = trailer axle midpoint,
Sordalen 1993) is derived in docs/chained_forms.md.

Every map is checked in ``tests/test_chained.py``: the time derivative of the
chained coordinates along the *physical* model equals the chained right-hand
side, map o inverse is the identity, and the physical origin (the goal of every
vehicle) maps to the chained origin exactly, so that chained-form laws need no
goal shift.  The printed (6.24) and (6.31) fail
that check (see docs/ERRATA.md).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

import numpy as np

from nh_mujoco import errors
from nh_mujoco.jit import kernel
from nh_mujoco.kinematics.base import Array, SingularSet, columns
from nh_mujoco.kinematics.vehicles import CarParams, CarTrailerParams, FiretruckParams, UnicycleParams


@dataclasses.dataclass(frozen=True)
class ChainedForm:
    """State/input maps between a vehicle and its chained form.

    Attributes:
      vehicle: vehicle name.
      chains: 0-based indices of each chain in ``x``; chain k is driven by
        input ``v_{k+2}`` (``v[:, k+1]``) at its first index.
      to_chained(q, p) -> x;  from_chained(x, p) -> q
      inputs_to_chained(q, u, p) -> v;  inputs_from_chained(q, v, p) -> u
      singular: where the maps are undefined (``domain=True``: valid where margin > 0).
      reference: equation numbers / literature.
    """

    vehicle: str
    chains: tuple[tuple[int, ...], ...]
    to_chained: Callable[[Array, Any], Array]
    from_chained: Callable[[Array, Any], Array]
    inputs_to_chained: Callable[[Array, Array, Any], Array]
    inputs_from_chained: Callable[[Array, Array, Any], Array]
    singular: SingularSet
    reference: str

    @property
    def n(self) -> int:
        return 1 + sum(len(c) for c in self.chains)

    def rhs(self, x: Array, v: Array) -> Array:
        """Chained right-hand side (6.2)/(6.37), vectorised over the batch axis."""
        x = np.atleast_2d(x)
        v = np.atleast_2d(v)
        out = np.empty_like(x)
        out[:, 0] = v[:, 0]
        for k, chain in enumerate(self.chains):
            out[:, chain[0]] = v[:, k + 1]
            for a, b in zip(chain[:-1], chain[1:], strict=False):
                out[:, b] = x[:, a] * v[:, 0]
        return out


# --- unicycle (6.20)-(6.24), thesis z = (theta, x, y), u1 = omega, u2 = v ----------------------

def _uni_to(q: Array, p: UnicycleParams) -> Array:
    x, y, th = q.T
    return columns(th, x * np.cos(th) + y * np.sin(th), x * np.sin(th) - y * np.cos(th))


def _uni_from(xc: Array, p: UnicycleParams) -> Array:
    x1, x2, x3 = xc.T
    return columns(x2 * np.cos(x1) + x3 * np.sin(x1), x2 * np.sin(x1) - x3 * np.cos(x1), x1)


def _uni_u_to(q: Array, u: Array, p: UnicycleParams) -> Array:
    x3 = _uni_to(q, p)[:, 2]
    v, w = u.T
    # (6.24) corrected (ERRATA): v2 = u2 - x3 u1, not u2 - z3 u1.
    return columns(w, v - x3 * w)


def _uni_u_from(q: Array, vc: Array, p: UnicycleParams) -> Array:
    x3 = _uni_to(q, p)[:, 2]
    v1, v2 = vc.T
    return columns(v2 + x3 * v1, v1)


def unicycle_inputs_to_chained_as_printed(q: Array, u: Array) -> Array:
    """(6.24) exactly as printed, ``v2 = u2 - z3 u1`` with z3 = y. Kept only to document the erratum."""
    x, y, th = np.atleast_2d(q).T
    v, w = np.atleast_2d(u).T
    return columns(w, v - y * w)


UNICYCLE = ChainedForm(
    vehicle="unicycle",
    chains=((1, 2),),
    to_chained=_uni_to,
    from_chained=_uni_from,
    inputs_to_chained=_uni_u_to,
    inputs_from_chained=_uni_u_from,
    singular=SingularSet("chained", lambda q, p: np.ones(len(q)),
                         "none: the unicycle's chained map (6.20)-(6.24) is global", domain=True),
    reference="(6.20)-(6.24), v2 corrected to u2 - x3 u1",
)


# --- car (6.31), thesis z = (phi, x, y, theta), u1 = phi_rate, u2 = v ---------------------------
# The tractor part (x2 and its input coefficients) is shared with the firetruck (6.36), whose cab
# is this car with wheelbase l0.

def _tractor_x2(th: Array, ph: Array, l: float) -> Array:
    """x2 = tan(phi) / (l cos^3 theta): (6.31) / (6.36) with the wheelbase l kept general."""
    return np.tan(ph) / (l * np.cos(th) ** 3)


def _tractor_phi(th: Array, x2: Array, l: float) -> Array:
    """Inverse of :func:`_tractor_x2` for phi in (-pi/2, pi/2)."""
    phi: Array = np.arctan(l * x2 * np.cos(th) ** 3)
    return phi


def _tractor_a1_a2(th: Array, ph: Array, l: float) -> tuple[Array, Array]:
    """x2' = a1 v1 + a2 phi_rate with v1 = cos(theta) v: a1 = 3 tan(th) tan^2(ph) / (l^2 cos^4 th),
    a2 = sec^2(ph) / (l cos^3 th) (6.31), (6.36)."""
    c = np.cos(th)
    a1 = 3.0 * np.tan(th) * np.tan(ph) ** 2 / (l ** 2 * c ** 4)
    a2 = 1.0 / (l * np.cos(ph) ** 2 * c ** 3)
    return a1, a2


def _car_to(q: Array, p: CarParams) -> Array:
    x, y, th, ph = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return columns(x, _tractor_x2(th, ph, p.l), np.tan(th), y)


def _car_from(xc: Array, p: CarParams) -> Array:
    x1, x2, x3, x4 = xc.T
    th = np.arctan(x3)
    return columns(x1, x4, th, _tractor_phi(th, x2, p.l))


def _car_u_to(q: Array, u: Array, p: CarParams) -> Array:
    th, ph = q[:, 2], q[:, 3]
    v, ph_rate = u.T
    # (6.31) corrected (ERRATA): v1 = cos(theta) u2 (drive speed), not cos(theta) u1.
    v1 = np.cos(th) * v
    a1, a2 = _tractor_a1_a2(th, ph, p.l)
    return columns(v1, a1 * v1 + a2 * ph_rate)


def _car_u_from(q: Array, vc: Array, p: CarParams) -> Array:
    out = np.empty((len(q), 2))
    car_inputs_rows(np.asarray(q, dtype=float), np.asarray(vc, dtype=float), float(p.l), out)
    return out


@kernel
def car_inputs_rows(q: Array, vc: Array, l: float, out: Array) -> None:
    """Row by row, the car's inputs ``out`` (N, 2) = (v, phi_rate) of chained inputs ``vc`` (N, 2) at
    states ``q`` (N, 4): ``v = v1 / cos(theta)``, ``phi_rate = (v2 - a1 v1) / a2`` with the a1, a2 of
    :func:`_tractor_a1_a2` (6.31), in its order of operations. Compiled: it is every car chained law's
    last step in every control period; its tan and pow are the C library's (numpy's SIMD ones differ in
    the last bit)."""
    for r in range(q.shape[0]):
        th, ph = q[r, 2], q[r, 3]
        c = math.cos(th)
        tp, cp = math.tan(ph), math.cos(ph)
        a1 = 3.0 * math.tan(th) * (tp * tp) / (l * l * math.pow(c, 4.0))
        a2 = 1.0 / (l * (cp * cp) * math.pow(c, 3.0))
        v1 = vc[r, 0]
        out[r, 0] = v1 / c
        out[r, 1] = (vc[r, 1] - a1 * v1) / a2


def car_inputs_to_chained_as_printed(q: Array, u: Array, l: float = 1.0) -> Array:
    """(6.31) exactly as printed, ``v1 = cos(theta) u1`` with u1 the steering rate. Documents the erratum."""
    q = np.atleast_2d(q)
    th, ph = q[:, 2], q[:, 3]
    v, ph_rate = np.atleast_2d(u).T
    c3 = np.cos(th) ** 3
    v1 = np.cos(th) * ph_rate
    v2 = (1 + np.tan(ph) ** 2) / (l * c3) * ph_rate + 3 * np.tan(th) * np.tan(ph) ** 2 / (l ** 2 * c3) * v
    return columns(v1, v2)


CAR = ChainedForm(
    vehicle="car",
    chains=((1, 2, 3),),
    to_chained=_car_to,
    from_chained=_car_from,
    inputs_to_chained=_car_u_to,
    inputs_from_chained=_car_u_from,
    singular=SingularSet("chained", lambda q, p: np.minimum(np.cos(q[:, 2]), np.cos(q[:, 3])),
                         "(6.31) needs |theta| < pi/2 and |phi| < pi/2", domain=True),
    reference="(6.31), v1 corrected to cos(theta) * v",
)


# --- firetruck (6.34)-(6.37) -------------------------------------------------------------------
# Thesis z = (x, y, phi0, theta0, phi1, theta1); ours q = (x, y, theta0, phi0, theta1, phi1).
# Thesis inputs u1 = v, u2 = phi0_rate, u3 = phi1_rate (the same order as ours).  With
# beta = theta1 - theta0 + phi1 and the hitch angle delta = theta1 - theta0:
#   x1 = x, x2 = tan(phi0) / (l0 cos^3 theta0), x3 = tan(theta0), x4 = y,
#   x5 = -sin(beta) / (l1 cos(phi1) cos(theta0)) = -(sin delta + cos delta tan phi1) / (l1 cos theta0),
#   x6 = theta1;   v1 = cos(theta0) v,  v2 = a1 v1 + a2 phi0_rate,  v3 = a3 v1 + a4 phi1_rate.
# The thesis sets l0 = l1 = 1; the 1/l0 and 1/l1 factors here make the maps exact for any l0, l1.

def firetruck_input_coefficients(q: Array, p: FiretruckParams) -> tuple[Array, Array, Array, Array]:
    """``(a1, a2, a3, a4)`` of (6.36) for general l0, l1; ``q`` is ``(N, 6)`` in physical order.

    a1, a2: as the car's (6.31) with l = l0.
    a3 = [cos(beta) tan(phi0) / l0 - sin(beta) tan(phi0) tan(theta0) / l0
          + cos(beta) sin(beta) / (l1 cos phi1)] / (l1 cos(phi1) cos^2(theta0)),
    a4 = -cos(theta1 - theta0) / (l1 cos^2(phi1) cos(theta0))   (zero at a 90 deg hitch angle).
    For l0 = l1 = 1 these equal the printed a1..a4 (checked in tests/test_chained.py).
    """
    th0, ph0, th1, ph1 = q[:, 2], q[:, 3], q[:, 4], q[:, 5]
    a1, a2 = _tractor_a1_a2(th0, ph0, p.l0)
    be = th1 - th0 + ph1
    cb, sb, cp1, c0, tp0 = np.cos(be), np.sin(be), np.cos(ph1), np.cos(th0), np.tan(ph0)
    a3 = (cb * tp0 / p.l0 - sb * tp0 * np.tan(th0) / p.l0 + cb * sb / (p.l1 * cp1)) / (p.l1 * cp1 * c0 ** 2)
    a4 = -np.cos(th1 - th0) / (p.l1 * cp1 ** 2 * c0)
    return a1, a2, a3, a4


def _fire_to(q: Array, p: FiretruckParams) -> Array:
    x, y, th0, ph0, th1, ph1 = q.T
    x5 = -np.sin(th1 - th0 + ph1) / (p.l1 * np.cos(ph1) * np.cos(th0))
    return columns(x, _tractor_x2(th0, ph0, p.l0), np.tan(th0), y, x5, th1)


def _fire_from(xc: Array, p: FiretruckParams) -> Array:
    x1, x2, x3, x4, x5, x6 = xc.T
    th0 = np.arctan(x3)
    dl = x6 - th0  # hitch angle theta1 - theta0
    # x5 = -(sin dl + cos dl tan phi1) / (l1 cos th0)  =>  tan phi1 = (-l1 cos(th0) x5 - sin dl) / cos dl
    ph1 = np.arctan((-p.l1 * np.cos(th0) * x5 - np.sin(dl)) / np.cos(dl))
    return columns(x1, x4, th0, _tractor_phi(th0, x2, p.l0), x6, ph1)


def _fire_u_to(q: Array, u: Array, p: FiretruckParams) -> Array:
    v, ph0_rate, ph1_rate = u.T
    a1, a2, a3, a4 = firetruck_input_coefficients(q, p)
    v1 = np.cos(q[:, 2]) * v
    return columns(v1, a1 * v1 + a2 * ph0_rate, a3 * v1 + a4 * ph1_rate)


def _fire_u_from(q: Array, vc: Array, p: FiretruckParams) -> Array:
    v1, v2, v3 = vc.T
    a1, a2, a3, a4 = firetruck_input_coefficients(q, p)
    return columns(v1 / np.cos(q[:, 2]), (v2 - a1 * v1) / a2, (v3 - a3 * v1) / a4)


def _fire_margin(q: Array, p: FiretruckParams) -> Array:
    th0, ph0, th1, ph1 = q[:, 2], q[:, 3], q[:, 4], q[:, 5]
    return np.minimum(np.minimum(np.cos(th0), np.cos(ph0)), np.minimum(np.cos(ph1), np.cos(th1 - th0)))


FIRETRUCK = ChainedForm(
    vehicle="firetruck",
    chains=((1, 2, 3), (4, 5)),
    to_chained=_fire_to,
    from_chained=_fire_from,
    inputs_to_chained=_fire_u_to,
    inputs_from_chained=_fire_u_from,
    singular=SingularSet(
        "chained", _fire_margin,
        "(6.36) needs cos(theta0) > 0, cos(phi0) > 0, cos(phi1) > 0 and cos(theta1 - theta0) > 0 "
        "(a4 = 0 at a 90 deg hitch angle: phi1_rate = (v3 - a3 v1) / a4 is undefined)", domain=True),
    reference="(6.34)-(6.37), general l0, l1 (thesis: l0 = l1 = 1)",
)


# --- car with trailer: not converted in the thesis; Sordalen (1993), car with n trailers, n = 1 ---
# Flat output: the trailer axle midpoint P = (x - d cos theta1, y - d sin theta1).  With
# alpha = theta - theta1 (hitch angle), t1 = tan(theta1), ta = tan(alpha), tp = tan(phi):
#   x1 = P_x + d = x + 2 d sin^2(theta1 / 2),  x5 = P_y,  x4 = t1,  x3 = dx4/dx1 = ta / (d cos^3 theta1),
#   x2 = dx3/dx1 = A tp + B,   A = 1 / (l d cos^4(theta1) cos^3(alpha)),
#                              B = (3 t1 ta^2 - ta - ta^3) / (d^2 cos^4 theta1),
#   v1 = P_x' = cos(theta1) cos(alpha) v,   v2 = x2' = a v + b phi_rate,   b = A sec^2(phi),
#   a  = (A_alpha tp + B_alpha)(tp / l - sin(alpha) / d) + (A_theta1 tp + B_theta1) sin(alpha) / d,
#   A_alpha = 3 ta A,  A_theta1 = 4 t1 A,
#   B_alpha  = (6 t1 ta - 1 - 3 ta^2)(1 + ta^2) / (d^2 cos^4 theta1),
#   B_theta1 = (3 (1 + t1^2) ta^2 + 4 t1 (3 t1 ta^2 - ta - ta^3)) / (d^2 cos^4 theta1).
# x1 is P_x shifted by the constant d (the chained form is invariant under shifts of x1), so that
# the physical origin maps to the chained origin exactly; it is written 2 d sin^2(theta1 / 2), not
# d - d cos(theta1), so that no cancellation leaves an absolute rounding floor ~d * 1e-16 near the
# goal.  Derivation: docs/chained_forms.md.


def _ct_x1_offset(th1: Array, d: float) -> Array:
    """``x1 - x = d (1 - cos theta1) = 2 d sin^2(theta1 / 2)``: exact 0 at theta1 = 0, no cancellation."""
    return 2.0 * d * np.sin(0.5 * th1) ** 2


def _ct_pieces(q: Array, p: CarTrailerParams) -> tuple[Array, Array, Array, Array]:
    """Coefficients of x2 = A tan(phi) + B and of v2 = a v + b phi_rate for the car with trailer."""
    th, ph, th1 = q[:, 2], q[:, 3], q[:, 4]
    al = th - th1
    t1, ta, tp = np.tan(th1), np.tan(al), np.tan(ph)
    k = 1.0 / (p.d ** 2 * np.cos(th1) ** 4)
    A = 1.0 / (p.l * p.d * np.cos(th1) ** 4 * np.cos(al) ** 3)
    B = (3.0 * t1 * ta ** 2 - ta - ta ** 3) * k
    B_al = (6.0 * t1 * ta - 1.0 - 3.0 * ta ** 2) * (1.0 + ta ** 2) * k
    B_t1 = (3.0 * (1.0 + t1 ** 2) * ta ** 2 + 4.0 * t1 * (3.0 * t1 * ta ** 2 - ta - ta ** 3)) * k
    sa = np.sin(al)
    a = (3.0 * ta * A * tp + B_al) * (tp / p.l - sa / p.d) + (4.0 * t1 * A * tp + B_t1) * sa / p.d
    b = A * (1.0 + tp ** 2)
    return A, B, a, b


def _ct_to(q: Array, p: CarTrailerParams) -> Array:
    x, y, th, ph, th1 = q.T
    A, B, _, _ = _ct_pieces(q, p)
    x3 = np.tan(th - th1) / (p.d * np.cos(th1) ** 3)
    return columns(x + _ct_x1_offset(th1, p.d), A * np.tan(ph) + B, x3, np.tan(th1), y - p.d * np.sin(th1))


def _ct_from(xc: Array, p: CarTrailerParams) -> Array:
    x1, x2, x3, x4, x5 = xc.T
    th1 = np.arctan(x4)
    al = np.arctan(p.d * np.cos(th1) ** 3 * x3)
    q = columns(x1 - _ct_x1_offset(th1, p.d), x5 + p.d * np.sin(th1), th1 + al, np.zeros_like(x1), th1)
    A, B, _, _ = _ct_pieces(q, p)  # A, B do not depend on phi
    q[:, 3] = np.arctan((x2 - B) / A)
    return q


def _ct_u_to(q: Array, u: Array, p: CarTrailerParams) -> Array:
    v, ph_rate = u.T
    _, _, a, b = _ct_pieces(q, p)
    th, th1 = q[:, 2], q[:, 4]
    return columns(np.cos(th1) * np.cos(th - th1) * v, a * v + b * ph_rate)


def _ct_u_from(q: Array, vc: Array, p: CarTrailerParams) -> Array:
    v1, v2 = vc.T
    _, _, a, b = _ct_pieces(q, p)
    th, th1 = q[:, 2], q[:, 4]
    v = v1 / (np.cos(th1) * np.cos(th - th1))
    return columns(v, (v2 - a * v) / b)


def _ct_margin(q: Array, p: CarTrailerParams) -> Array:
    th, ph, th1 = q[:, 2], q[:, 3], q[:, 4]
    return np.minimum(np.minimum(np.cos(th1), np.cos(th - th1)), np.cos(ph))


CAR_TRAILER = ChainedForm(
    vehicle="car_trailer",
    chains=((1, 2, 3, 4),),
    to_chained=_ct_to,
    from_chained=_ct_from,
    inputs_to_chained=_ct_u_to,
    inputs_from_chained=_ct_u_from,
    singular=SingularSet(
        "chained", _ct_margin,
        "car-trailer chained form needs cos(theta1) > 0, cos(theta - theta1) > 0 and cos(phi) > 0",
        domain=True),
    reference="not in the thesis; Sordalen (1993) car with n trailers (n = 1), flat output = trailer axle "
              "midpoint (x1 shifted by d so the origin maps to 0); derived in docs/chained_forms.md, general l, d",
)


CHAINED: dict[str, ChainedForm] = {
    "unicycle": UNICYCLE, "car": CAR, "car_trailer": CAR_TRAILER, "firetruck": FIRETRUCK,
}


def get_chained(vehicle: str) -> ChainedForm:
    try:
        return CHAINED[vehicle]
    except KeyError:
        raise errors.unknown_name("vehicle with a chained form", vehicle, CHAINED) from None
