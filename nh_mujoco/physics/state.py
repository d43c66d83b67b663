"""The physical kinematic state of a MuJoCo vehicle, read by name, and its inverse.

One named-accessor layer between MjData and the kinematic side (docs/style.md, item 3): nothing outside
this module reads or writes a vehicle's qpos by position. Addresses are looked up once, by joint and
site name, from the compiled model; the readers then work on plain ``(N, nq)`` arrays, so the same code
serves one ``MjData`` (``data.qpos[None]``), a ``mujoco.batch.Batch`` (``batch.qpos``) and dm_control.

Measured state (``VehicleState.read``), kinematic model order (``nh_mujoco.kinematics``):

* ``x, y``: world position of site ``ref`` (axle midpoint / rear-axle midpoint) = free-joint position
  + R(chassis quaternion) * (site offset in the chassis frame);
* ``theta`` / ``theta0``: heading of the chassis x axis projected on the ground,
  ``atan2(R[1,0], R[0,0])``, made continuous (unwrapped) against the previous reading, because the
  laws see an unwrapped heading in the ideal simulator too;
* ``phi`` / ``phi0``: the bicycle-equivalent angle of the two steering joints, the mean of their inverse
  Ackermann values (``nh_mujoco.servo.bicycle_angle`` says why);
* ``theta1``: ``theta + hitch`` (the hitch joint is the first, vertical, hinge of the trailer; the
  passive ``hitch_pitch`` after it does not change the yaw);
* ``phi1``: the ``tiller`` joint.

Inverse (``VehicleState.initial_qpos``): free joint at the pose that puts ``ref`` at (x, y) with heading
theta and the driven wheels' lowest points exactly at ground height (geometric contact, zero
penetration), steering joints at their Ackermann angles, hitch = theta1 - theta, tiller = phi1, every
velocity zero. The physics runner then *settles* it (``nh_mujoco.physics.runner.settle``): a few
hundred milliseconds of simulation with the wheels held and the steering servos at their angles let
the contacts compress (~0.05 mm) and the trailer pitch find its rest, after which
``VehicleState.aligned_qpos`` moves the chassis horizontally (translation + rotation about the
vertical, which changes no contact) so that x, y and theta are exactly those asked for, and the
velocities are zeroed.

Wheel contacts (``WheelContacts``): one MuJoCo contact sensor per wheel against the floor (added to the
spec by :func:`add_contact_sensors`) gives the normal force and the contact-point velocity; the slip
speed is its tangential part, the speed of the wheel's material point at the contact relative to the
ground (0 for pure rolling).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from nh_mujoco import errors
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.base import wrap_angle
from nh_mujoco.physics.kernels import ABSENT, read_rows
from nh_mujoco.physics.models import geometry, layout, vehicle_of
from nh_mujoco.physics.robots import torque_wheel_speed_limit
from nh_mujoco.servo import ServoPlant, ackermann_angles

_CONTACT_FIELDS = (mujoco.mjtConDataField.mjCONDATA_FOUND, mujoco.mjtConDataField.mjCONDATA_FORCE,
                   mujoco.mjtConDataField.mjCONDATA_DIST, mujoco.mjtConDataField.mjCONDATA_LINVEL)
# found (1), force in the contact frame (3, normal first), distance (1, < 0: penetration), linvel in the
# contact frame (3, normal first)
_CONTACT_DIM = 8
_HULL_FIELDS = (mujoco.mjtConDataField.mjCONDATA_FOUND,)


def wheelbase_key(vehicle: str) -> str | None:
    """Name of the wheelbase parameter of the kinematic model (``l`` or ``l0``), None for the unicycle."""
    for key in ("l", "l0"):
        if key in layout(vehicle).stretch:
            return key
    return None


class VehicleState:
    """Named reader/writer of one vehicle's kinematic state on ``(N, nq)`` qpos arrays.

    ``models`` (one per row, compiled from the same spec as ``model``): rows whose true geometry
    differs (a model-parameter error per run) are read with their own lengths (the reference site's
    offset, wheelbase, front track and ride height become (N,) columns where they differ; the same
    operations, elementwise, so a row reads exactly what a reader of its own model reads)."""

    def __init__(self, model: mujoco.MjModel, models: list[mujoco.MjModel] | None = None):
        self.vehicle = vehicle_of(model)
        self.kin = get_model(self.vehicle)
        self.layout = layout(self.vehicle)
        self.nq = model.nq
        free = model.joint("chassis")
        if int(free.type[0]) != int(mujoco.mjtJoint.mjJNT_FREE):
            raise errors.BadParameterError(f"joint 'chassis' of {self.vehicle} must be a free joint")
        self._free = int(free.qposadr[0])
        chassis = int(free.bodyid[0])
        ref = model.site("ref")
        if int(ref.bodyid[0]) != chassis:
            raise errors.BadParameterError(f"site 'ref' of {self.vehicle} must sit on the chassis body")
        self._adr = {name: int(model.joint(name).qposadr[0]) for name in self.layout.joints[1:]}
        self._dof = {name: int(model.joint(name).dofadr[0]) for name in self.layout.joints[1:]}
        rows = [model] if models is None else list(models)
        for other in rows:
            if (other.nq, other.nv) != (model.nq, model.nv):
                raise errors.BadParameterError(f"the models of a batch must have the sizes of the first: "
                                               f"nq, nv = {other.nq}, {other.nv} vs {model.nq}, {model.nv}")
        known: dict[int, tuple[np.ndarray, float, float, float]] = {}
        geo = [known.setdefault(id(m), self._geometry(m, chassis)) if id(m) not in known else known[id(m)]
               for m in rows]
        self._ref = _per_row([g[0] for g in geo])   # (3,) or, where the rows differ, (3, N)
        self.wheelbase, self.front_track, self.ride_height = (_per_row([g[i] for g in geo]) for i in (1, 2, 3))
        self._names = self.kin.state_names
        # column of each state read() fills, and the qpos/qvel addresses it reads
        self._col = {name: self.kin.index(name) for name in self._names}
        self._drive_dof = np.array([self._dof[name] for name in self.layout.drive], dtype=np.intp)
        self._kernel_inputs()

    def _kernel_inputs(self) -> None:
        """The arrays :func:`~nh_mujoco.physics.kernels.read_rows` reads: the lengths as (R, 3) / (R,)
        rows (R = 1 or N), the output columns and the joints' qpos addresses."""
        self._ref_rows = np.ascontiguousarray(np.atleast_2d(np.asarray(self._ref, dtype=float).T))
        self._wheelbase_rows = np.atleast_1d(np.asarray(self.wheelbase, dtype=float))
        self._front_track_rows = np.atleast_1d(np.asarray(self.front_track, dtype=float))
        lay, kin, col = self.layout, self.kin, self._col
        steer, tiller = (kin.steering_states + ("", ""))[:2]
        self._read_cols = np.array([col[self._names[0]], col[self._names[1]], col[self._names[2]],
                                    col[steer] if lay.steer else ABSENT, col["theta1"] if lay.hitch else ABSENT,
                                    col[tiller] if lay.tiller else ABSENT], dtype=np.intp)
        adr = self._adr
        self._read_adrs = np.array([adr[lay.steer[0]] if lay.steer else ABSENT,
                                    adr[lay.steer[1]] if lay.steer else ABSENT,
                                    adr[lay.hitch] if lay.hitch else ABSENT,
                                    adr[lay.tiller[0]] if lay.tiller else ABSENT], dtype=np.intp)

    def _geometry(self, model: mujoco.MjModel, chassis: int) -> tuple[np.ndarray, float, float, float]:
        """(site ``ref``'s offset in the chassis frame, wheelbase, front track, ride height) of ``model``;
        the ride height is that of the chassis origin above the ground when the driven wheels touch it
        (level chassis)."""
        geo = geometry(model)
        key = wheelbase_key(self.vehicle)
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        z_chassis = data.body(chassis).xpos[2]
        drops = [z_chassis - data.body(w).xpos[2] + model.geom(w).size[2] for w in self.layout.drive]
        return (np.array(model.site("ref").pos, dtype=float), float(geo[key]) if key else 0.0,
                float(geo.get("front_track", 0.0)), float(max(drops)))

    # -- reading ----------------------------------------------------------------------------------
    @property
    def quat_address(self) -> int:
        """qpos address of the chassis orientation quaternion (w, x, y, z)."""
        return self._free + 3

    @property
    def kernel_args(self) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The arguments of :func:`~nh_mujoco.physics.kernels.read_rows` after ``has_previous`` that
        describe this reader (free joint address, lengths, columns, joint addresses)."""
        return (self._free, self._ref_rows, self._wheelbase_rows, self._front_track_rows, self._read_cols,
                self._read_adrs)

    def _quat(self, qpos: np.ndarray) -> np.ndarray:
        return qpos[:, self._free + 3:self._free + 7]

    @staticmethod
    def _rotate(quat: np.ndarray, vec: np.ndarray) -> np.ndarray:
        """R(quat) @ vec for each row: quat (N, 4) (w, x, y, z), vec (3,) -> (N, 3)."""
        w, x, y, z = quat.T
        a, b, c = vec
        return np.stack([(1 - 2 * (y * y + z * z)) * a + 2 * (x * y - w * z) * b + 2 * (x * z + w * y) * c,
                         2 * (x * y + w * z) * a + (1 - 2 * (x * x + z * z)) * b + 2 * (y * z - w * x) * c,
                         2 * (x * z - w * y) * a + 2 * (y * z + w * x) * b + (1 - 2 * (x * x + y * y)) * c], axis=1)

    def pose(self, qpos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, y) of site ``ref`` and the chassis yaw in [-pi, pi), each (N,)."""
        qpos = np.atleast_2d(qpos)
        quat = self._quat(qpos)
        ref = qpos[:, self._free:self._free + 3] + self._rotate(quat, self._ref)
        w, x, y, z = quat.T
        yaw = np.arctan2(2 * (x * y + w * z), 1 - 2 * (y * y + z * z))
        return ref[:, 0], ref[:, 1], yaw

    def uprightness(self, qpos: np.ndarray) -> np.ndarray:
        """World z component of the chassis z axis (N,): 1 level, 0 on its side, < 0 upside down."""
        w, x, y, z = self._quat(np.atleast_2d(qpos)).T
        up: np.ndarray = 1 - 2 * (x * x + y * y)
        return up

    @property
    def drive_dofs(self) -> np.ndarray:
        """The qvel addresses of the driven wheels' joints, left before right (what :meth:`wheel_speeds` reads)."""
        return self._drive_dof

    def wheel_speeds(self, qvel: np.ndarray) -> np.ndarray:
        """Driven-wheel spin rates (N, n_drive) [rad/s] from qvel (N, nv), left before right."""
        return np.atleast_2d(qvel)[:, self._drive_dof]

    def joint(self, qpos: np.ndarray, name: str) -> np.ndarray:
        """Angle (N,) of hinge ``name`` (read by name; unknown names list the vehicle's joints)."""
        if name not in self._adr:
            raise errors.unknown_name(f"joint of {self.vehicle}", name, self._adr)
        return np.atleast_2d(qpos)[:, self._adr[name]]

    def read(self, qpos: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
        """Kinematic state (N, n) of qpos (N, nq); headings continuous against ``previous`` (N, n) if given.

        Computed row by row by the compiled :func:`~nh_mujoco.physics.kernels.read_rows`: ``pose()``'s
        operations without the z component of the site offset, then the joints."""
        if not (isinstance(qpos, np.ndarray) and qpos.ndim == 2 and qpos.dtype == np.float64
                and qpos.flags.c_contiguous):
            qpos = np.ascontiguousarray(np.atleast_2d(np.asarray(qpos, dtype=float)))
        n = len(qpos)
        rows = max(len(self._ref_rows), len(self._wheelbase_rows), len(self._front_track_rows))
        if rows > 1 and rows != n:
            raise errors.BadShapeError(f"this reader reads {rows} rows (one model each), got {n}")
        out = np.empty((n, len(self._names)))
        if previous is None:
            prev, has_previous = out, False
        else:
            prev, has_previous = np.ascontiguousarray(np.atleast_2d(previous), dtype=float), True
            if prev.shape != out.shape:
                raise errors.BadShapeError(f"previous states must have shape {out.shape}, got {prev.shape}")
        read_rows(qpos, prev, has_previous, *self.kernel_args, out)
        return out

    # -- writing ----------------------------------------------------------------------------------
    def initial_qpos(self, q: np.ndarray, qpos0: np.ndarray) -> np.ndarray:
        """qpos (N, nq) that realises kinematic states ``q`` (N, n) at rest, wheels touching the ground;
        joints not set by ``q`` (wheel spin, hitch pitch) keep their values in ``qpos0`` (nq,)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        out = np.tile(np.asarray(qpos0, dtype=float), (len(q), 1))
        theta = self.kin.get(q, self._names[2])
        quat = np.stack([np.cos(theta / 2), 0 * theta, 0 * theta, np.sin(theta / 2)], axis=1)
        out[:, self._free + 3:self._free + 7] = quat
        offset = self._rotate(quat, self._ref)
        out[:, self._free] = self.kin.get(q, self._names[0]) - offset[:, 0]
        out[:, self._free + 1] = self.kin.get(q, self._names[1]) - offset[:, 1]
        out[:, self._free + 2] = self.ride_height
        lay = self.layout
        if lay.steer:
            phi = self.kin.get(q, self.kin.steering_states[0])
            left, right = ackermann_angles(phi, self.wheelbase, self.front_track)
            out[:, self._adr[lay.steer[0]]], out[:, self._adr[lay.steer[1]]] = left, right
        if lay.hitch:
            out[:, self._adr[lay.hitch]] = self.kin.get(q, "theta1") - theta
        if lay.tiller:
            out[:, self._adr[lay.tiller[0]]] = self.kin.get(q, self.kin.steering_states[1])
        return out

    def aligned_qpos(self, qpos: np.ndarray, q: np.ndarray) -> np.ndarray:
        """qpos moved horizontally (rotation about the vertical through ``ref`` + translation) so that
        the measured x, y and heading equal those of ``q`` (N, n); height, tilt and joints unchanged."""
        qpos = np.array(np.atleast_2d(qpos), dtype=float)
        q = np.atleast_2d(q)
        x, y, yaw = self.pose(qpos)
        d = wrap_angle(self.kin.get(q, self._names[2]) - yaw)
        c, s = np.cos(d / 2), np.sin(d / 2)
        w0, x0, y0, z0 = self._quat(qpos).T.copy()
        # rotation about world z by d, applied on the left: (c, 0, 0, s) * (w0, x0, y0, z0)
        quat = np.stack([c * w0 - s * z0, c * x0 - s * y0, c * y0 + s * x0, c * z0 + s * w0], axis=1)
        quat /= np.linalg.norm(quat, axis=1, keepdims=True)
        qpos[:, self._free + 3:self._free + 7] = quat
        offset = self._rotate(quat, self._ref)
        qpos[:, self._free] = self.kin.get(q, self._names[0]) - offset[:, 0]
        qpos[:, self._free + 1] = self.kin.get(q, self._names[1]) - offset[:, 1]
        return qpos


def _per_row(values: list) -> Any:
    """The value of every row, if they are all equal (a float, or a (3,) offset); else the rows' values
    as an (N,) array (offsets: (3, N), unpacked by component)."""
    first = values[0]
    if all(np.array_equal(v, first) for v in values[1:]):
        return first
    return np.stack([np.asarray(v, dtype=float) for v in values], axis=-1)


def servo_plant(model: mujoco.MjModel) -> ServoPlant:
    """The :class:`~nh_mujoco.servo.ServoPlant` of a compiled vehicle model (geometry and actuators by name)."""
    vehicle = vehicle_of(model)
    lay = layout(vehicle)
    geo = geometry(model)
    names = tuple(model.actuator(i).name for i in range(model.nu))
    if sorted(names) != sorted(lay.actuators):
        raise errors.BadParameterError(f"the actuators of the {vehicle} model are {names}, expected {lay.actuators}")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    share = mujoco.mj_getTotalmass(model) / len(lay.drive) * geo["wheel_radius"] ** 2
    lag, limit = [], []
    low, high = list(model.actuator_ctrlrange[:, 0]), list(model.actuator_ctrlrange[:, 1])
    torque_speed = torque_wheel_speed_limit(model)   # a robot with torque wheels (physics.robots), else None
    for i, name in enumerate(names):
        gain, bias = model.actuator_gainprm[i, 0], model.actuator_biasprm[i]
        if torque_speed is not None and name in lay.drive:   # PI loops (servo.torque) track the speed command
            lag.append(0.0)
            limit.append(0.0)
            low[i], high[i] = -torque_speed, torque_speed
        elif bias[1] == 0:  # velocity servo: force = kv (ctrl - qdot); J_eff / kv
            dof = int(model.joint(name).dofadr[0])
            lag.append(float((full[dof, dof] + share) / gain))
            limit.append(float(np.max(np.abs(model.actuator_forcerange[i])) / gain) if model.actuator_forcelimited[i]
                         else float(np.max(np.abs(model.actuator_ctrlrange[i]))))
        else:  # position servo: kp (ctrl - q) - kv qdot; ramp lag kv / kp
            lag.append(float(-bias[2] / gain))
    key = wheelbase_key(vehicle)
    return ServoPlant(vehicle=vehicle, actuators=names,
                      ctrl_low=tuple(float(v) for v in low), ctrl_high=tuple(float(v) for v in high),
                      lag=tuple(lag), drive=lay.drive, steer=lay.steer, tiller=lay.tiller,
                      wheel_radius=geo["wheel_radius"], track=geo["track"],
                      wheelbase=geo[key] if key else 0.0, front_track=geo.get("front_track", 0.0),
                      wheel_integral_limit=min(limit))


def add_contact_sensors(spec: mujoco.MjSpec, vehicle: str) -> tuple[str, ...]:
    """Add one contact sensor ``contact_<wheel>`` per wheel against geom ``floor`` (found, force,
    distance, linvel; the deepest contact) and one ``contact_hull_<geom>`` per hull geom (found); returns
    the wheel names in sensor order."""
    lay = layout(vehicle)
    for name, fields in [(w, _CONTACT_FIELDS) for w in lay.wheels] + [(h, _HULL_FIELDS) for h in lay.hull]:
        sensor = spec.add_sensor()
        sensor.name = f"contact_{'hull_' if name in lay.hull else ''}{name}"
        sensor.type = mujoco.mjtSensor.mjSENS_CONTACT
        sensor.objtype = mujoco.mjtObj.mjOBJ_GEOM
        sensor.objname = name
        sensor.reftype = mujoco.mjtObj.mjOBJ_GEOM
        sensor.refname = "floor"
        sensor.intprm = [sum(1 << int(f) for f in fields), 1, 1]  # data fields, reduce = mindist, num = 1
    return lay.wheels


def vehicle_weight(model: mujoco.MjModel) -> float:
    """The weight of the whole vehicle [N]: total mass times gravity (per run in a batch of models that
    differ in payload)."""
    return float(mujoco.mj_getTotalmass(model) * np.linalg.norm(model.opt.gravity))


class WheelContacts:
    """Reads the contact sensors of :func:`add_contact_sensors` from ``(N, nsensordata)`` arrays
    (sensor addresses only: the same for every model compiled from one spec; :attr:`weight` is that of
    ``model``, see :func:`vehicle_weight` for other runs' models)."""

    def __init__(self, model: mujoco.MjModel):
        vehicle = vehicle_of(model)
        self.wheels = layout(vehicle).wheels
        self._adr = []
        for wheel in self.wheels:
            s = model.sensor(f"contact_{wheel}")
            if int(s.dim[0]) != _CONTACT_DIM:
                raise errors.BadParameterError(
                    f"sensor contact_{wheel} must have {_CONTACT_DIM} values, got {int(s.dim[0])}")
            self._adr.append(int(s.adr[0]))
        # the sensordata columns read per wheel: found, normal force, the two tangential velocities
        self.columns = np.array([a + c for a in self._adr for c in (0, 1, 6, 7)], dtype=np.intp)
        self.depth_columns = np.array([a + 4 for a in self._adr], dtype=np.intp)   # each wheel's distance
        self.hull = layout(vehicle).hull
        self.hull_columns = np.array([int(model.sensor(f"contact_hull_{h}").adr[0]) for h in self.hull],
                                     dtype=np.intp)
        self.weight = vehicle_weight(model)

    def penetration(self, sensordata: np.ndarray) -> np.ndarray:
        """How deep each wheel is in the floor [m] (N, n_wheels): minus the contact distance, 0 for a
        wheel off the ground (its sensor then reports 0)."""
        depth: np.ndarray = -np.atleast_2d(sensordata)[:, self.depth_columns]
        return depth

    def hull_contact(self, sensordata: np.ndarray) -> np.ndarray:
        """(N, n_hull) bool: a hull geom (chassis, trailer body) touches the floor."""
        touching: np.ndarray = np.atleast_2d(sensordata)[:, self.hull_columns] > 0
        return touching

    def read(self, sensordata: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(slip speed [m/s], normal force [N]) per wheel, each (N, n_wheels); 0 for a wheel off the ground."""
        return self.decode(np.atleast_2d(sensordata)[:, self.columns])

    def decode(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`read` of the sensordata columns :attr:`columns` (..., 4 W), gathered beforehand (e.g. one
        row per control period, decoded after the loop); elementwise, so any batching gives the same bits."""
        blocks = values.reshape(values.shape[:-1] + (len(self.wheels), 4))   # found, normal, tangential x2
        found = blocks[..., 0] > 0
        normal = np.where(found, blocks[..., 1], 0.0)
        slip = np.where(found, np.hypot(blocks[..., 2], blocks[..., 3]), 0.0)
        return slip, normal
