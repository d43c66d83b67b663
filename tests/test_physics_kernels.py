"""The physics loop's compiled kernels (nh_mujoco.physics.kernels): each fault code on synthetic rows,
the state read against the numpy formulas of pose(), a batch row against the same row alone."""

from __future__ import annotations

import numpy as np
import pytest

from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.base import wrap_angle
from nh_mujoco.physics.kernels import FAULTS, after_period, fault_codes, period_faults
from nh_mujoco.physics.runner import PENETRATION_LIMIT, PhysicsOptions, build_model
from nh_mujoco.physics.state import VehicleState, WheelContacts

VEHICLES = ("unicycle", "car", "car_trailer", "firetruck")


def _rows(vehicle: str, n: int, seed: int = 0):
    """A reader, its contacts and n random placed states: (reader, contacts, qpos (n, nq), q (n, n))."""
    model = build_model(vehicle, PhysicsOptions())
    reader = VehicleState(model)
    rng = np.random.default_rng(seed)
    q = rng.uniform(-1.0, 1.0, (n, reader.kin.n)) * 0.5
    q[:, reader.kin.index(reader.kin.state_names[2])] *= 6.0   # headings up to +-1.5 rad
    return reader, WheelContacts(model), reader.initial_qpos(q, model.qpos0), q, model


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_the_state_read_inverts_the_placement_and_matches_pose(vehicle):
    reader, _, qpos, q, _ = _rows(vehicle, 50)
    got = reader.read(qpos)
    assert np.allclose(got, q, rtol=0, atol=1e-14)
    x, y, yaw = reader.pose(qpos)     # numpy formulas; the kernel uses libm's atan2 (a few ulp apart at most)
    assert np.allclose(got[:, 0], x, rtol=0, atol=1e-15) and np.allclose(got[:, 1], y, rtol=0, atol=1e-15)
    assert np.allclose(got[:, 2], yaw, rtol=0, atol=4e-16)


def test_headings_are_continuous_against_the_previous_reading():
    reader, _, qpos, q, _ = _rows("car", 4)
    previous = q.copy()
    previous[:, 2] += np.array([2, -2, 4, 0]) * np.pi     # the same headings, turned by whole turns
    got = reader.read(qpos, previous=previous)
    assert np.allclose(got[:, 2], previous[:, 2], rtol=0, atol=1e-12)
    # what wrap_angle gives, in numpy
    assert np.allclose(got[:, 2], previous[:, 2] + wrap_angle(reader.read(qpos)[:, 2] - previous[:, 2]), atol=1e-15)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_a_batch_row_reads_what_it_reads_alone(vehicle):
    reader, _, qpos, q, _ = _rows(vehicle, 17, seed=3)
    batch = reader.read(qpos, previous=q)
    alone = np.concatenate([reader.read(qpos[i:i + 1], previous=q[i:i + 1]) for i in range(17)])
    assert np.array_equal(batch, alone)


def _faults(reader, contacts, qpos, qvel, q, sensors, warn, warn0, blowup=1e6):
    codes = fault_codes(len(qpos))
    count = period_faults(qpos, qvel, q, sensors, warn, warn0, reader.quat_address, blowup, 0.5,
                          contacts.depth_columns, PENETRATION_LIMIT, contacts.hull_columns, codes)
    return count, [FAULTS[c] for c in codes]


def test_every_fault_code_is_found_in_the_runners_order():
    reader, contacts, qpos, q, model = _rows("car_trailer", 8)
    qvel = np.zeros((8, model.nv))
    sensors = np.zeros((8, model.nsensordata))
    warn0 = np.zeros((8, 8), dtype=np.int32)
    warn = warn0.copy()
    assert _faults(reader, contacts, qpos, qvel, q, sensors, warn, warn0) == (0, [""] * 8)
    warn[1, 3] = 1                                   # a new MuJoCo warning
    qvel[2, 4] = np.nan                              # non-finite physics
    q[3, 0] = 2e6                                    # beyond blowup
    quat = reader.quat_address
    qpos[4, quat:quat + 4] = [np.cos(0.6), np.sin(0.6), 0.0, 0.0]   # rolled 69 deg: up = cos(1.2) < 0.5
    sensors[5, contacts.hull_columns[0]] = 1.0                       # a hull geom on the floor
    sensors[6, contacts.depth_columns[1]] = -1.5 * PENETRATION_LIMIT  # a wheel 15 mm deep
    sensors[7, contacts.depth_columns[0]] = -0.5 * PENETRATION_LIMIT  # 5 mm: not a fault
    warn[2, 0] = 1                                   # row 2 also warns: the warning is named first
    count, names = _faults(reader, contacts, qpos, qvel, q, sensors, warn, warn0)
    assert count == 6
    assert names == ["", "warning", "warning", "huge", "tipped", "hull", "sunk", ""]


def test_after_period_is_the_read_the_checks_and_the_record_in_one_call():
    reader, contacts, qpos, q, model = _rows("firetruck", 6, seed=5)
    rng = np.random.default_rng(1)
    qvel = rng.standard_normal((6, model.nv))
    sensors = rng.uniform(0.0, 1e-3, (6, model.nsensordata))
    sensors[:, contacts.hull_columns] = 0.0
    warn = np.zeros((6, 8), dtype=np.int32)
    checks = (reader.quat_address, 1e6, 0.5, contacts.depth_columns, PENETRATION_LIMIT, contacts.hull_columns)
    out, codes, record = np.empty_like(q), fault_codes(6), np.empty((6, len(contacts.columns)))
    wheels = np.empty((6, len(reader.drive_dofs)))
    count = after_period(qpos, qvel, sensors, warn, warn, q, reader.kernel_args, checks, contacts.columns,
                         reader.drive_dofs, out, codes, record, wheels)
    assert np.array_equal(out, reader.read(qpos, previous=q))
    assert count == 0 and not codes.any()
    assert np.array_equal(record, sensors[:, contacts.columns])
    assert np.array_equal(wheels, reader.wheel_speeds(qvel))


def test_a_reader_of_per_row_models_refuses_another_batch_size():
    model = build_model("car", PhysicsOptions())
    other = build_model("car", PhysicsOptions(), get_model("car").params(l=1.1))   # a longer true wheelbase
    reader = VehicleState(model, [model, other])
    qpos = np.tile(model.qpos0, (3, 1))
    with pytest.raises(ValueError, match="reads 2 rows"):
        reader.read(qpos)
