"""Compiled per-row kernels of the physics loop: the kinematic state read from qpos, and the test of a
period's physics for the faults that stop a run (docs/physics_performance.md, "The compiled kernels").

Each kernel loops over the rows of ``(N, ...)`` arrays in scalar code compiled by numba
(``nh_mujoco.jit.kernel``), so a row of a batch computes exactly what the same run alone does.

:func:`read_rows` is :meth:`nh_mujoco.physics.state.VehicleState.read` (its docstring has the
formulas): site ``ref``'s position R(q) * offset + the free joint's position, the heading
``atan2(R[1,0], R[0,0])`` unwrapped against the previous reading, the bicycle angle of the two steering
joints (``nh_mujoco.servo.geometry.bicycle_of``), ``theta + hitch`` and the tiller.

:func:`period_faults` gives each row a :data:`FAULTS` code: the first of a new MuJoCo warning, a
non-finite value (qpos, qvel or the state read), a state beyond ``blowup``, a tipped chassis, a hull
geom touching the floor, a wheel deeper in the floor than the limit.
"""

from __future__ import annotations

import math

import numpy as np

from nh_mujoco.jit import kernel
from nh_mujoco.kinematics.base import Array, IntArray
from nh_mujoco.servo.geometry import bicycle_of

FAULTS = ("", "warning", "non-finite", "huge", "tipped", "hull", "sunk")
"""The codes of :func:`period_faults`: 0 no fault, then in the order the runner names the reason."""

ABSENT = -1
"""A column or address of :func:`read_rows` the vehicle does not have (no steering, hitch or tiller)."""


@kernel
def _unwrapped(heading: float, previous: float) -> float:
    """``previous + wrap(heading - previous)``, wrap to [-pi, pi) as ``kinematics.base.wrap_angle``."""
    d = heading - previous
    if not (d >= -math.pi and d < math.pi):
        d = (d + math.pi) % (2.0 * math.pi) - math.pi
    return previous + d


@kernel
def read_rows(qpos: Array, previous: Array, has_previous: bool, free: int, ref: Array, wheelbase: Array,
              front_track: Array, cols: IntArray, adrs: IntArray, out: Array) -> None:
    """The kinematic state of every row of ``qpos`` (N, nq) into ``out`` (N, n).

    ``previous`` (N, n): the last state read, whose heading the new one is made continuous against
    (if ``has_previous``; else any (N, n) array, unused); ``free``: the chassis free joint's qpos
    address; ``ref`` (R, 3), ``wheelbase`` and ``front_track`` (R,): site ``ref``'s offset and the
    lengths, each with R = 1 (every row the same) or N (row i's own) rows; ``cols``: the output
    columns of x, y, heading, steering angle, trailer heading, tiller angle; ``adrs``: the qpos
    addresses of the left and right steering joints, the hitch and the tiller (:data:`ABSENT` where
    there is none)."""
    for i in range(qpos.shape[0]):
        g = i if ref.shape[0] > 1 else 0
        gw = i if wheelbase.shape[0] > 1 else 0
        gf = i if front_track.shape[0] > 1 else 0
        w, x, y, z = qpos[i, free + 3], qpos[i, free + 4], qpos[i, free + 5], qpos[i, free + 6]
        a, b, c = ref[g, 0], ref[g, 1], ref[g, 2]
        yz = y * y + z * z
        out[i, cols[0]] = qpos[i, free] + ((1 - 2 * yz) * a + 2 * (x * y - w * z) * b + 2 * (x * z + w * y) * c)
        out[i, cols[1]] = qpos[i, free + 1] + (2 * (x * y + w * z) * a + (1 - 2 * (x * x + z * z)) * b
                                               + 2 * (y * z - w * x) * c)
        heading = math.atan2(2 * (x * y + w * z), 1 - 2 * yz)
        if has_previous:
            heading = _unwrapped(heading, previous[i, cols[2]])
        out[i, cols[2]] = heading
        if cols[3] != ABSENT:
            out[i, cols[3]] = bicycle_of(qpos[i, adrs[0]], qpos[i, adrs[1]], wheelbase[gw], front_track[gf])
        if cols[4] != ABSENT:
            out[i, cols[4]] = heading + qpos[i, adrs[2]]
        if cols[5] != ABSENT:
            out[i, cols[5]] = qpos[i, adrs[3]]


@kernel
def _finite_row(a: Array, i: int) -> bool:
    """Whether every value of row ``i`` of ``a`` is finite (indexed in place: no row views)."""
    for j in range(a.shape[1]):
        if not math.isfinite(a[i, j]):
            return False
    return True


@kernel
def _row_fault(i: int, qpos: Array, qvel: Array, q: Array, sensors: Array, warn: IntArray, warn0: IntArray,
               quat: int, blowup: float, upright_min: float, depth_cols: IntArray, depth_limit: float,
               hull_cols: IntArray) -> int:
    for j in range(warn.shape[1]):
        if warn[i, j] > warn0[i, j]:
            return 1
    if not (_finite_row(qpos, i) and _finite_row(qvel, i) and _finite_row(q, i)):
        return 2
    for j in range(q.shape[1]):
        if not abs(q[i, j]) <= blowup:
            return 3
    x, y = qpos[i, quat + 1], qpos[i, quat + 2]
    if 1 - 2 * (x * x + y * y) < upright_min:
        return 4
    for c in range(hull_cols.shape[0]):
        if sensors[i, hull_cols[c]] > 0:
            return 5
    for c in range(depth_cols.shape[0]):
        if -sensors[i, depth_cols[c]] > depth_limit:
            return 6
    return 0


@kernel
def period_faults(qpos: Array, qvel: Array, q: Array, sensors: Array, warn: IntArray, warn0: IntArray, quat: int,
                  blowup: float, upright_min: float, depth_cols: IntArray, depth_limit: float,
                  hull_cols: IntArray, codes: IntArray) -> int:
    """Each row's :data:`FAULTS` code into ``codes`` (N,), after a period: ``qpos`` (N, nq), ``qvel``
    (N, nv), the state read ``q`` (N, n), ``sensors`` (N, nsensordata), MuJoCo's warning counters
    ``warn`` against those before the run ``warn0`` (N, nwarning); ``quat``: the chassis quaternion's
    qpos address; the contact sensors' distance columns (a wheel's depth is minus its distance) and
    the hull sensors' found columns. Returns how many rows have a fault."""
    faults = 0
    for i in range(qpos.shape[0]):
        codes[i] = _row_fault(i, qpos, qvel, q, sensors, warn, warn0, quat, blowup, upright_min, depth_cols,
                              depth_limit, hull_cols)
        if codes[i]:
            faults += 1
    return faults


@kernel
def after_period(qpos: Array, qvel: Array, sensors: Array, warn: IntArray, warn0: IntArray, previous: Array,
                 reader: tuple, checks: tuple, record_cols: IntArray, drive_dofs: IntArray, q: Array,
                 codes: IntArray, record: Array, wheels: Array) -> int:
    """One control period's reading, in one call: the state ``q`` (N, n) (:func:`read_rows` of
    ``reader``, the arguments after ``has_previous``, headings continuous against ``previous``), the
    fault ``codes`` (:func:`period_faults` of ``checks``, its arguments after ``warn0``), the
    sensordata columns ``record_cols`` copied into ``record`` (N, len(record_cols)) and the driven
    wheels' speeds, the qvel columns ``drive_dofs``, into ``wheels`` (N, len(drive_dofs)). Returns how
    many rows have a fault."""
    free, ref, wheelbase, front_track, cols, adrs = reader
    read_rows(qpos, previous, True, free, ref, wheelbase, front_track, cols, adrs, q)
    quat, blowup, upright_min, depth_cols, depth_limit, hull_cols = checks
    faults: int = period_faults(qpos, qvel, q, sensors, warn, warn0, quat, blowup, upright_min, depth_cols,
                                depth_limit, hull_cols, codes)
    for i in range(sensors.shape[0]):
        for c in range(record_cols.shape[0]):
            record[i, c] = sensors[i, record_cols[c]]
        for c in range(drive_dofs.shape[0]):
            wheels[i, c] = qvel[i, drive_dofs[c]]
    return faults


def fault_codes(n: int) -> IntArray:
    """A buffer for :func:`period_faults` of ``n`` rows."""
    return np.zeros(n, dtype=np.intp)
