"""Chained forms of the four vehicles, checked against the physical kinematic models.

For every entry of ``CHAINED`` (and for non-default geometry, since the thesis only treats
l = l0 = l1 = d = 1):

(a) d/dt to_chained(q) along the *physical* model ``get_model(v).f`` equals
    ``cf.rhs(to_chained(q), inputs_to_chained(q, u))``.  The derivative is the directional
    derivative J(q) f(q, u), taken by complex step (exact to rounding, no truncation error);
    a 6th-order central difference cross-checks the complex step itself.
(b) from_chained o to_chained = id and to_chained o from_chained = id;
(c) the input maps are inverse to each other;
(d) the singular margin is positive exactly on the validity region written out below from the
    equations, and states outside it are flagged;
(e) the printed (6.24) and (6.31) fail check (a) -- the errata;
(f) the printed firetruck a1..a4 (6.36), copied verbatim, equal the implemented ones.
"""

from __future__ import annotations

import numpy as np
import pytest

from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.chained import (
    CHAINED,
    car_inputs_to_chained_as_printed,
    firetruck_input_coefficients,
    get_chained,
    unicycle_inputs_to_chained_as_printed,
)

N_SAMPLES = 1000
INSIDE = 0.2  # samples satisfy every validity cosine > INSIDE ("well inside")

# Validity regions written out from the equations (independent of the code's margin functions):
# every listed cosine must be > 0.
REGION = {
    "unicycle": lambda m, q: [],
    "car": lambda m, q: [np.cos(m.get(q, "theta")), np.cos(m.get(q, "phi"))],
    "car_trailer": lambda m, q: [np.cos(m.get(q, "theta1")), np.cos(m.get(q, "theta") - m.get(q, "theta1")),
                                 np.cos(m.get(q, "phi"))],
    "firetruck": lambda m, q: [np.cos(m.get(q, "theta0")), np.cos(m.get(q, "phi0")), np.cos(m.get(q, "phi1")),
                               np.cos(m.get(q, "theta1") - m.get(q, "theta0"))],
}

# Non-default geometry: the maps must be exact for any l, d, l0, l1 > 0.
GEOMETRY = {
    "unicycle": [{}],
    "car": [{}, {"l": 0.7}],
    "car_trailer": [{}, {"l": 1.4, "d": 0.6}, {"l": 0.5, "d": 2.0}],
    "firetruck": [{}, {"l0": 1.3, "l1": 0.7}, {"l0": 0.6, "l1": 1.8}],
}
CASES = [(v, g) for v in CHAINED for g in GEOMETRY[v]]
IDS = [v + ("" if not g else "-" + ",".join(f"{k}={x}" for k, x in g.items())) for v, g in CASES]


def test_every_vehicle_covered():
    assert set(CHAINED) == {"unicycle", "car", "car_trailer", "firetruck"}
    assert set(REGION) == set(CHAINED) == set(GEOMETRY)


def _valid(vehicle: str, q: np.ndarray, lo: float = 0.0) -> np.ndarray:
    conds = REGION[vehicle](get_model(vehicle), q)
    return np.all(np.stack(conds) > lo, axis=0) if conds else np.ones(len(q), dtype=bool)


def _sample(vehicle: str, seed: int, n: int = N_SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """States well inside the validity region (rejection from a box, angles in (-pi, pi)) and inputs."""
    model = get_model(vehicle)
    rng = np.random.default_rng(seed)
    angles = [model.index(s) for s in model.angle_states + model.steering_states]
    q = rng.uniform(-3.0, 3.0, size=(40 * n, model.n))
    q[:, angles] = rng.uniform(-np.pi, np.pi, size=(len(q), len(angles)))
    q = q[_valid(vehicle, q, INSIDE)]
    assert len(q) >= n, f"rejection sampling for {vehicle} kept only {len(q)} states"
    u = rng.uniform(-2.0, 2.0, size=(n, model.m))
    return q[:n], u


def _chained_rate(cf, model, q, u, p, h: float = 1e-20) -> np.ndarray:
    """d/dt to_chained(q) along q' = f(q, u): Im(T(q + i h f)) / h (complex step, no truncation error)."""
    qdot = model.f(q, u, p)
    return np.imag(cf.to_chained(q + 1j * h * qdot, p)) / h


def _chained_rate_fd6(cf, model, q, u, p, h: float = 1e-3) -> np.ndarray:
    """Same derivative by a 6th-order central difference (truncation O(h^6)); cross-check only."""
    qdot = model.f(q, u, p)
    def T(s):
        return cf.to_chained(q + s * qdot, p)
    return (45.0 * (T(h) - T(-h)) - 9.0 * (T(2 * h) - T(-2 * h)) + (T(3 * h) - T(-3 * h))) / (60.0 * h)


def _scaled_err(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a - b| / max(1, |b|): absolute error for O(1) values, relative for large ones.

    Needed because near the edge of the sampled region (cosines ~ 0.2) x2 of the car_trailer
    carries 1 / (cos^4 theta1 cos^3 alpha) ~ 1e5 and its rate more; double rounding alone is then
    ~1e-11 in absolute terms.
    """
    return np.abs(a - b) / np.maximum(1.0, np.abs(b))


@pytest.mark.parametrize("vehicle,geom", CASES, ids=IDS)
def test_chained_rhs_matches_physical_model(vehicle, geom):
    """(a) The chained form (6.2) holds along the physical model: derivative error <= 1e-7."""
    model, cf = get_model(vehicle), get_chained(vehicle)
    p = model.params(**geom)
    q, u = _sample(vehicle, seed=1)
    lhs = _chained_rate(cf, model, q, u, p)
    rhs = cf.rhs(cf.to_chained(q, p), cf.inputs_to_chained(q, u, p))
    assert lhs.shape == rhs.shape == (N_SAMPLES, model.n) and cf.n == model.n
    assert np.all(np.isfinite(rhs))
    err = _scaled_err(lhs, rhs)
    assert err.max() <= 1e-7, f"{vehicle}: max scaled derivative error {err.max():.2e}"


@pytest.mark.parametrize("vehicle", list(CHAINED))
def test_complex_step_agrees_with_sixth_order_difference(vehicle):
    """The complex-step derivative used in (a) agrees with an independent 6th-order difference."""
    model, cf = get_model(vehicle), get_chained(vehicle)
    p = model.params()
    q, u = _sample(vehicle, seed=2, n=200)
    cs = _chained_rate(cf, model, q, u, p)
    fd = _chained_rate_fd6(cf, model, q, u, p, h=1e-3 / (1.0 + np.abs(model.f(q, u, p)).max()))
    assert _scaled_err(fd, cs).max() < 1e-5


@pytest.mark.parametrize("vehicle,geom", CASES, ids=IDS)
def test_state_maps_are_inverse(vehicle, geom):
    """(b) from_chained(to_chained(q)) == q and to_chained(from_chained(x)) == x to 1e-9."""
    model, cf = get_model(vehicle), get_chained(vehicle)
    p = model.params(**geom)
    q, _ = _sample(vehicle, seed=3)
    assert np.abs(cf.from_chained(cf.to_chained(q, p), p) - q).max() <= 1e-9
    # chained points drawn directly in a box; keep those whose preimage is well inside the region
    x = np.random.default_rng(4).uniform(-3.0, 3.0, size=(20 * N_SAMPLES, model.n))
    x = x[_valid(vehicle, cf.from_chained(x, p), INSIDE)][:N_SAMPLES]
    assert len(x) == N_SAMPLES
    assert _scaled_err(cf.to_chained(cf.from_chained(x, p), p), x).max() <= 1e-9


@pytest.mark.parametrize("vehicle,geom", CASES, ids=IDS)
def test_input_maps_are_inverse(vehicle, geom):
    """(c) inputs_from_chained(q, inputs_to_chained(q, u)) == u to 1e-9, and the other way round."""
    model, cf = get_model(vehicle), get_chained(vehicle)
    p = model.params(**geom)
    q, u = _sample(vehicle, seed=5)
    assert np.abs(cf.inputs_from_chained(q, cf.inputs_to_chained(q, u, p), p) - u).max() <= 1e-9
    # Other direction.  The input map is linear, v = M(q) u; near the region's edge the car_trailer's
    # M has entries ~1e5 and u = M^-1 v is large, so v_i = sum_j M_ij u_j cancels terms ~1e7 down to
    # O(1) and loses digits to rounding (1.8e-8 absolute seen).  That is the conditioning of the map,
    # so the error is measured relative to sum_j |M_ij u_j| (the size of the cancelling terms).
    v = np.random.default_rng(6).uniform(-2.0, 2.0, size=u.shape)
    u_back = cf.inputs_from_chained(q, v, p)
    M = np.stack([cf.inputs_to_chained(q, np.broadcast_to(e, u.shape), p) for e in np.eye(model.m)], axis=-1)
    scale = np.maximum(1.0, np.abs(M * u_back[:, None, :]).sum(axis=-1))
    assert (np.abs(cf.inputs_to_chained(q, u_back, p) - v) / scale).max() <= 1e-9


def test_car_input_kernel_is_the_numpy_formula():
    """The car's compiled inverse input map equals (6.31)'s formula in numpy to 1e-15 of the terms' size
    (tan and pow: the C library's against numpy's SIMD ones), and exactly v1 / cos(theta) where numpy's
    cos is the C library's; NaN in, NaN out."""
    model, cf = get_model("car"), get_chained("car")
    for l in (1.0, 0.37, 2.5):
        p = model.params(l=l)
        q, _ = _sample("car", seed=11)
        v = np.random.default_rng(12).uniform(-2.0, 2.0, size=(len(q), 2))
        th, ph = q[:, 2], q[:, 3]
        c = np.cos(th)
        a1 = 3.0 * np.tan(th) * np.tan(ph) ** 2 / (l ** 2 * c ** 4)
        a2 = 1.0 / (l * np.cos(ph) ** 2 * c ** 3)
        u = cf.inputs_from_chained(q, v, p)
        assert np.array_equal(u[:, 0], v[:, 0] / c)
        scale = np.abs(v[:, 1] / a2) + np.abs(a1 * v[:, 0] / a2)
        assert np.all(np.abs(u[:, 1] - (v[:, 1] - a1 * v[:, 0]) / a2) <= 1e-15 * scale)
    q = np.array([[0.0, 0.0, np.nan, 0.1], [0.0, 0.0, 0.1, 0.2]])
    u = cf.inputs_from_chained(q, np.array([[1.0, 1.0], [np.nan, 1.0]]), model.params())
    assert np.isnan(u).all()


@pytest.mark.parametrize("vehicle", list(CHAINED))
def test_maps_are_rowwise(vehicle):
    """A batch gives bit-for-bit the rows of single evaluations (no cross-row operations)."""
    model, cf = get_model(vehicle), get_chained(vehicle)
    p = model.params()
    q, u = _sample(vehicle, seed=7, n=5)
    x, v = cf.to_chained(q, p), cf.inputs_to_chained(q, u, p)
    for i in range(len(q)):
        assert np.array_equal(cf.to_chained(q[i:i + 1], p)[0], x[i])
        assert np.array_equal(cf.inputs_to_chained(q[i:i + 1], u[i:i + 1], p)[0], v[i])
        assert np.array_equal(cf.from_chained(x[i:i + 1], p)[0], cf.from_chained(x, p)[i])
        assert np.array_equal(cf.inputs_from_chained(q[i:i + 1], v[i:i + 1], p)[0], cf.inputs_from_chained(q, v, p)[i])


@pytest.mark.parametrize("vehicle", list(CHAINED))
def test_margin_positive_exactly_on_region(vehicle):
    """(d) margin > 0 on the samples, and (margin > 0) == region over a box that crosses its edges."""
    model, cf = get_model(vehicle), get_chained(vehicle)
    p = model.params()
    q, _ = _sample(vehicle, seed=8)
    assert np.all(cf.singular.margin(q, p) > 0) and not cf.singular.inside(q, p).any()
    assert cf.singular.domain
    rng = np.random.default_rng(9)
    qb = rng.uniform(-2 * np.pi, 2 * np.pi, size=(20000, model.n))
    assert np.array_equal(cf.singular.margin(qb, p) > 0, _valid(vehicle, qb))


# States just outside one condition each (all other angles 0.3 rad, well inside).
D95 = np.deg2rad(95.0)
OUTSIDE = {
    "unicycle": [],  # the unicycle map (6.20) is global
    "car": [{"theta": np.pi / 2 + 0.1}, {"phi": D95}, {"phi": -D95}],
    "car_trailer": [{"theta1": np.pi / 2 + 0.1, "theta": np.pi / 2 + 0.1}, {"theta": 0.3 + D95},
                    {"theta": 0.3 - D95}, {"phi": D95}],
    "firetruck": [{"theta0": np.pi / 2 + 0.1, "theta1": np.pi / 2 + 0.1}, {"phi0": D95}, {"phi1": -D95},
                  {"theta1": 0.3 + D95}, {"theta1": 0.3 - D95}],  # the last two: hitch angle +-95 deg
}


@pytest.mark.parametrize("vehicle", list(CHAINED))
def test_inside_flags_states_outside_region(vehicle):
    """(d) ``singular.inside`` is True off the region; a state near the origin is not flagged."""
    model, cf = get_model(vehicle), get_chained(vehicle)
    p = model.params()
    base = np.full(model.n, 0.3)
    assert not cf.singular.inside(base, p).any()
    if vehicle == "unicycle":
        q = base.copy()
        q[model.index("theta")] = np.pi / 2 + 0.1
        assert not cf.singular.inside(q, p).any()  # global map: nothing is flagged
    for change in OUTSIDE[vehicle]:
        q = base.copy()
        for name, val in change.items():
            q[model.index(name)] = val
        assert cf.singular.inside(q, p).all(), f"{vehicle} {change} not flagged"


def test_firetruck_a4_vanishes_at_right_hitch_angle():
    """a4 = 0 at a 90 deg hitch angle: the phi1_rate map (v3 - a3 v1) / a4 is undefined there."""
    model = get_model("firetruck")
    p = model.params()
    q = np.array([[0.1, 0.2, 0.3, 0.2, 0.3 + np.pi / 2, 0.4], [0.1, 0.2, 0.3, 0.2, 0.3 - np.pi / 2, -0.4]])
    a4 = firetruck_input_coefficients(q, p)[3]
    assert np.abs(a4).max() < 1e-15
    assert get_chained("firetruck").singular.inside(q, p).all()


def _printed_error(vehicle, printed):
    model, cf = get_model(vehicle), get_chained(vehicle)
    p = model.params()
    q, u = _sample(vehicle, seed=10)
    lhs = _chained_rate(cf, model, q, u, p)
    return np.abs(lhs - cf.rhs(cf.to_chained(q, p), printed(q, u))).max(axis=1)


def test_printed_unicycle_input_map_fails():
    """(e) (6.24) as printed, v2 = u2 - z3 u1 (z3 = y), violates the chained form; ERRATA: u2 - x3 u1."""
    err = _printed_error("unicycle", unicycle_inputs_to_chained_as_printed)
    assert np.median(err) > 1e-2 and err.max() > 1.0


def test_printed_car_input_map_fails():
    """(e) (6.31) as printed, v1 = cos(theta) u1 (u1 = steering rate), fails; ERRATA: cos(theta) u2."""
    err = _printed_error("car", car_inputs_to_chained_as_printed)
    assert np.median(err) > 1e-2 and err.max() > 1.0


def test_firetruck_coefficients_equal_thesis_verbatim():
    """(f) a1..a4 of (6.36) as printed (l0 = l1 = 1, thesis z = (x, y, phi0, theta0, phi1, theta1))."""
    model = get_model("firetruck")
    q, u = _sample("firetruck", seed=11)
    z3, z4, z5, z6 = (model.get(q, s) for s in ("phi0", "theta0", "phi1", "theta1"))
    sec, tan, sin, cos = (lambda a: 1 / np.cos(a)), np.tan, np.sin, np.cos
    a1 = 3 * tan(z3) ** 2 * tan(z4) * sec(z4) ** 4
    a2 = sec(z3) ** 2 * sec(z4) ** 3
    a3 = (cos(z5 - z4 + z6) * tan(z3) * sec(z5) * sec(z4) ** 2
          + cos(z5 - z4 + z6) * sin(z5 - z4 + z6) * sec(z5) ** 2 * sec(z4) ** 2
          - sin(z5 - z4 + z6) * sec(z5) * sec(z4) ** 2 * tan(z3) * tan(z4))
    a4 = -cos(z5 - z4 + z6) * sec(z4) * sec(z5) - sin(z5 - z4 + z6) * sec(z5) * sec(z4) * tan(z5)
    p = model.params()
    for k, (mine, printed) in enumerate(zip(firetruck_input_coefficients(q, p), (a1, a2, a3, a4), strict=False), 1):
        assert _scaled_err(mine, printed).max() < 1e-12, f"a{k}"
    # and (6.36)'s v2 = a1 v1 + a2 u2, v3 = a3 v1 + a4 u3, v1 = cos(z4) u1 are what the map returns
    v1 = cos(z4) * u[:, 0]
    v = np.stack([v1, a1 * v1 + a2 * u[:, 1], a3 * v1 + a4 * u[:, 2]], axis=-1)
    assert _scaled_err(get_chained("firetruck").inputs_to_chained(q, u, p), v).max() < 1e-12
    # the printed state map (6.36), l0 = l1 = 1
    x = np.stack([model.get(q, "x"), sec(z4) ** 3 * tan(z3), tan(z4), model.get(q, "y"),
                  -sin(z5 - z4 + z6) * sec(z5) * sec(z4), z6], axis=-1)
    assert _scaled_err(get_chained("firetruck").to_chained(q, p), x).max() < 1e-12


@pytest.mark.parametrize("vehicle,geom", CASES, ids=IDS)
def test_physical_origin_maps_to_chained_origin_exactly(vehicle, geom):
    """The goal q* = 0 of every vehicle is x = 0 exactly (== 0.0, not to a tolerance), both ways.

    Chained-form laws act on x directly; a non-zero image of the goal (as the car_trailer's
    former x1 = x - d cos(theta1) = -d) would make them steer to the wrong point.  The inputs
    map zero to zero as well.
    """
    model, cf = get_model(vehicle), get_chained(vehicle)
    p = model.params(**geom)
    assert np.array_equal(model.goal(p), np.zeros(model.n))
    origin = np.zeros((1, model.n))
    assert np.all(cf.to_chained(origin, p) == 0.0)
    assert np.all(cf.from_chained(origin, p) == 0.0)
    assert np.all(cf.inputs_to_chained(origin, np.zeros((1, model.m)), p) == 0.0)


def test_car_trailer_x1_has_no_rounding_floor_near_the_goal():
    """x1 = x + 2 d sin^2(theta1 / 2): relative (not absolute ~1e-16) precision near the goal.

    With the cancelling form x - d cos(theta1) + d, a state 1e-20 from the goal gave x1 = 0 or
    ~1e-16; here x1 keeps its value to full relative precision.
    """
    model, cf = get_model("car_trailer"), get_chained("car_trailer")
    p = model.params()
    q = np.array([[1e-20, 0.0, 0.0, 0.0, 1e-12], [-3e-18, 0.0, 0.0, 0.0, 0.0]])
    x1 = cf.to_chained(q, p)[:, 0]
    np.testing.assert_allclose(x1, [1e-20 + 0.5e-24, -3e-18], rtol=1e-15)
