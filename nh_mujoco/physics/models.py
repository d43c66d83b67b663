"""The MJCF vehicles: loading, run-settable parameters, and geometry measured from the compiled model.

The files live in ``models/`` at the repository root (Menagerie layout, see ``models/*/README.md``),
installed as the package data ``nh_mujoco.models`` (:data:`MODELS_DIR`):
``models/<vehicle>/scene.xml`` includes ``<vehicle>.xml`` and the common floor. This module is the one
source of truth for what the physics layer shares with the kinematic side:

* the geometric parameters (``l``, ``d``, ``l0``, ``l1``) have the names and defaults of the kinematic
  model's parameters (``nh_mujoco.kinematics.get_model(v).params()``); the files match the defaults and
  :func:`load_spec` moves bodies and sites for other values;
* :func:`geometry` *measures* those lengths (and track, wheel radius) from a compiled model, so the
  servo layer never uses a number the MJCF does not have;
* :data:`LAYOUTS` names the joints, actuators and sites the servo layer drives and reads (a test
  checks them against the files).

Conventions (all vehicles): chassis frame x forward, y left, z up, origin at the kinematic reference
point (axle midpoint of the unicycle, rear-axle midpoint of the car and tractor) at axle height, site
``ref``. Wheel joints spin about the wheel's y axis, positive = rolling forward; their velocity
actuators take rad/s (``v = r * omega``). Steering and tiller hinges are vertical, positive = turned
left (counter-clockwise from above); their position actuators take rad. The hitch joint angle is
``theta1 - theta`` (trailer heading minus tractor heading). The free joint is called ``chassis``.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
from pathlib import Path
from typing import Any, Mapping

import mujoco
import numpy as np

from nh_mujoco import errors
from nh_mujoco.kinematics import get_model
from nh_mujoco.kinematics.base import coerce_like


class MjcfError(errors.NhMujocoError):
    """A missing, unreadable, malformed or uncompilable MJCF file; the message names the file and
    quotes MuJoCo's own message."""


def _find_models_dir() -> Path:
    """The MJCF folder: ``models/`` of the source checkout this package is imported from, else the
    installed package data ``nh_mujoco.models``.

    The checkout comes first so that a checkout on ``PYTHONPATH`` reads its own files even when an
    editable install of another checkout maps ``nh_mujoco.models`` elsewhere (an editable install of
    the same checkout gives the same folder). MuJoCo resolves the ``<include>``s relative to each
    file, so the files must be on disk, as they are in an installed wheel; a zipped install is refused.
    """
    checkout = Path(__file__).resolve().parents[2]
    if (checkout / "pyproject.toml").is_file() and (checkout / "models" / "README.md").is_file():
        return checkout / "models"
    try:
        installed = importlib.resources.files("nh_mujoco.models")
    except ModuleNotFoundError:
        return checkout / "models"  # neither: load_spec names the missing file
    if not isinstance(installed, Path):
        raise MjcfError(f"the MJCF files {installed} are not on disk (a zipped install?); MuJoCo needs files")
    return installed


MODELS_DIR = _find_models_dir()
"""The MJCF folder (``models/`` of the source checkout, else the installed ``nh_mujoco.models``)."""


@dataclasses.dataclass(frozen=True)
class Stretch:
    """A geometric parameter realised by stretching one body's frame along its x axis.

    ``length`` is the distance between sites ``start`` and ``end``, both direct children of ``body``;
    :func:`load_spec` scales by ``value / length`` the x-coordinates of every site, geom and child
    body of ``body``, and the x half-length of its longitudinal boxes (``size[0] > size[1]``:
    chassis, trailer box, drawbar; axle beams keep their thickness).
    """

    body: str
    start: str
    end: str


@dataclasses.dataclass(frozen=True)
class Layout:
    """Names of one vehicle's MJCF elements (joint name == actuator name where both exist).

    Attributes:
      drive: driven wheels: hinge joints and their velocity actuators [rad/s], left before right.
      steer: front steering hinges and their position actuators [rad], left before right.
      tiller: the firetruck trailer's steered axle: hinge and position actuator [rad].
      passive: the other joints: undriven wheels and the trailer's hitch hinges.
      hitch: the passive vertical trailer hinge (angle = theta1 - theta), or None; a passive pitch
        hinge ``hitch_pitch`` follows it (a ball hitch's pitch freedom: determinate axle loads).
      sites: the named sites at kinematic reference points.
      stretch: geometric parameter name (as in the kinematic model) -> how it is realised.
      hull: the collision geoms of the vehicle's bodies (not wheels, not the unicycle's caster): they
        never touch the floor in a physical run (``nh_mujoco.physics.runner`` stops one that does).
    """

    drive: tuple[str, ...]
    steer: tuple[str, ...] = ()
    tiller: tuple[str, ...] = ()
    passive: tuple[str, ...] = ()
    hitch: str | None = None
    sites: tuple[str, ...] = ("ref",)
    stretch: Mapping[str, Stretch] = dataclasses.field(default_factory=dict)
    hull: tuple[str, ...] = ("chassis",)

    @property
    def actuators(self) -> tuple[str, ...]:
        return self.drive + self.steer + self.tiller

    @property
    def joints(self) -> tuple[str, ...]:
        """Every named joint, the free joint ``chassis`` first."""
        return ("chassis",) + self.drive + self.steer + self.tiller + self.passive

    @property
    def wheels(self) -> tuple[str, ...]:
        """Every wheel joint (= its body and collision geom)."""
        return self.drive + tuple(j for j in self.passive if not j.startswith("hitch"))


_CAR: dict[str, Any] = dict(drive=("wheel_rl", "wheel_rr"), steer=("steer_fl", "steer_fr"))
_FRONT_WHEELS = ("wheel_fl", "wheel_fr")
_TRAILER_WHEELS = ("trailer_wheel_l", "trailer_wheel_r")
_WHEELBASE = Stretch("chassis", "ref", "front_axle")
_TRAILER = Stretch("trailer", "hitch", "trailer_axle")
_TRAILER_SITES = ("ref", "front_axle", "hitch", "trailer_axle")
_HITCH = ("hitch", "hitch_pitch")

LAYOUTS: dict[str, Layout] = {
    "unicycle": Layout(drive=("wheel_left", "wheel_right")),
    "car": Layout(**_CAR, passive=_FRONT_WHEELS, sites=("ref", "front_axle"), stretch={"l": _WHEELBASE}),
    "car_trailer": Layout(**_CAR, passive=_FRONT_WHEELS + _TRAILER_WHEELS + _HITCH, hitch="hitch",
                          sites=_TRAILER_SITES, stretch={"l": _WHEELBASE, "d": _TRAILER}, hull=("chassis", "trailer")),
    "firetruck": Layout(**_CAR, tiller=("tiller",), passive=_FRONT_WHEELS + _TRAILER_WHEELS + _HITCH,
                        hitch="hitch", sites=_TRAILER_SITES, stretch={"l0": _WHEELBASE, "l1": _TRAILER},
                        hull=("chassis", "trailer")),
}
VEHICLES = tuple(LAYOUTS)

@dataclasses.dataclass(frozen=True)
class _Knob:
    group: str  # which vehicles have it: "all", or those with "drive" / "steer" / "tiller" actuators
    zero_ok: bool  # allowed range of a number: >= 0 if True, else > 0
    text: str
    size: int = 1  # 1: a number; 2, 3: that many numbers (checked by their own rule)
    rule: str = ""  # the allowed range in words where it is not ">= 0" / "> 0"


# Run-settable physical parameters (None = leave the file's value); the geometric ones come from the
# kinematic model. solref and the payload triples are checked on their own.
_KNOBS: dict[str, _Knob] = {
    "friction": _Knob("all", True, "ground sliding friction mu of the floor (governs every floor contact)"),
    "solref": _Knob("all", False, "contact (timeconst, dampratio) of the floor and every vehicle collision geom",
                    2, "both > 0"),
    "wheel_armature": _Knob("drive", True, "armature of the driven wheel joints [kg m^2]"),
    "wheel_kv": _Knob("drive", False, "velocity gain kv of the wheel servos [N m s/rad]"),
    "wheel_force": _Knob("drive", False, "torque limit of the wheel servos [N m]"),
    "steer_kp": _Knob("steer", False, "position gain kp of the steering servos [N m/rad]"),
    "steer_force": _Knob("steer", False, "torque limit of the steering servos [N m]"),
    "tiller_kp": _Knob("tiller", False, "position gain kp of the tiller servo [N m/rad]"),
    "tiller_force": _Knob("tiller", False, "torque limit of the tiller servo [N m]"),
    "chassis_mass": _Knob("all", False, "mass of the chassis body with its payload [kg] (without chassis_inertia "
                                        "its inertia scales with the mass)"),
    "chassis_com": _Knob("all", False, "centre of mass (x, y, z) of the chassis body in the chassis frame, from "
                                       "site ref (x forward, y left, z up) [m]", 3, "finite"),
    "payload": _Knob("all", True, "mass [kg] carried at the chassis centre of mass, added to the chassis body (its "
                                  "inertia scales with the mass; a study axis any vehicle takes)"),
    "chassis_inertia": _Knob("all", False, "principal moments of inertia (Ixx, Iyy, Izz) of the chassis body about "
                                           "its centre of mass, along the chassis axes [kg m^2]", 3,
                             "all > 0, each <= the sum of the other two"),
}
PAYLOAD = ("chassis_mass", "payload", "chassis_com", "chassis_inertia")
"""The payload parameters: the chassis body's inertial (mass, centre of mass, inertia); values only,
the model's sizes stay (one ``mujoco.batch.Batch`` runs models of different payloads)."""
PHYSICS_PARAMETERS = {name: f"{knob.text}, {knob.rule or ('>=' if knob.zero_ok else '>') + ' 0'}"
                      for name, knob in _KNOBS.items()}
"""Name -> description of every run-settable physical parameter (for listings)."""
PARAMETER_SIZES = {name: knob.size for name, knob in _KNOBS.items()}
"""Name -> how many numbers the parameter takes (1, or 2 for solref, 3 for chassis_com / chassis_inertia)."""
_NOT_OFFERED = {
    "wheel_friction": "the floor has priority 1, so its friction governs every wheel-floor contact: set 'friction'",
}


def layout(vehicle: str) -> Layout:
    """The :class:`Layout` of ``vehicle``; :class:`~nh_mujoco.errors.UnknownNameError` lists the vehicles."""
    try:
        return LAYOUTS[vehicle]
    except KeyError:
        raise errors.unknown_name("MuJoCo vehicle", vehicle, LAYOUTS) from None


def parameter_names(vehicle: str) -> tuple[str, ...]:
    """Names :func:`load_spec` accepts for ``vehicle``: physical ones, then the kinematic model's."""
    lay = layout(vehicle)
    groups = {"all": True, "drive": bool(lay.drive), "steer": bool(lay.steer), "tiller": bool(lay.tiller)}
    physical = tuple(k for k, knob in _KNOBS.items() if groups[knob.group])
    return physical + tuple(f.name for f in dataclasses.fields(get_model(vehicle).params_cls))


def scene_path(vehicle: str, models_dir: str | Path | None = None) -> Path:
    """``<models_dir>/<vehicle>/scene.xml`` (default :data:`MODELS_DIR`)."""
    layout(vehicle)
    return Path(MODELS_DIR if models_dir is None else models_dir) / vehicle / "scene.xml"


def load_spec(vehicle: str, *, models_dir: str | Path | None = None, **params: Any) -> mujoco.MjSpec:
    """Parse ``models/<vehicle>/scene.xml`` and apply run-settable parameters.

    Args:
      vehicle: ``unicycle``, ``car``, ``car_trailer`` or ``firetruck``.
      models_dir: another ``models/`` folder (tests); default :data:`MODELS_DIR`.
      **params: any of :func:`parameter_names` (``None`` keeps the file's value):
        ``friction`` (floor mu), ``solref`` ((timeconst, dampratio), timeconst >= 2 timesteps),
        ``wheel_armature``, ``wheel_kv``, ``wheel_force``, ``steer_kp``, ``steer_force``,
        ``tiller_kp``, ``tiller_force``, the payload ``chassis_mass`` [kg], ``chassis_com`` ((x, y, z)
        of the chassis centre of mass in the chassis frame [m]) and ``chassis_inertia`` ((Ixx, Iyy,
        Izz) about it along the chassis axes [kg m^2]), and the kinematic model's lengths (``l``; ``l``, ``d``;
        ``l0``, ``l1``), which move the front axle / trailer axle so that the MJCF matches
        ``get_model(vehicle).params(**lengths)``.

    Raises:
      UnknownNameError: unknown vehicle or parameter name.
      BadParameterError / NonFiniteError: a value outside its allowed range.
      MjcfError: the scene file is missing or malformed.
    """
    settings = _validate(vehicle, {k: v for k, v in params.items() if v is not None})
    path = scene_path(vehicle, models_dir)
    if not path.is_file():
        raise MjcfError(f"MJCF file {path} of vehicle {vehicle!r} not found")
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        raise MjcfError(f"MJCF file {path} of vehicle {vehicle!r} could not be read: {exc}") from None
    _apply(spec, vehicle, settings, path)
    return spec


def load_model(vehicle: str, *, models_dir: str | Path | None = None, **params: Any) -> mujoco.MjModel:
    """:func:`load_spec` then compile; a compile error raises :class:`MjcfError` naming the file."""
    spec = load_spec(vehicle, models_dir=models_dir, **params)
    try:
        return spec.compile()
    except ValueError as exc:
        raise MjcfError(f"MJCF file {scene_path(vehicle, models_dir)} of vehicle {vehicle!r} "
                        f"does not compile: {exc}") from None


def _validate(vehicle: str, params: Mapping[str, Any]) -> dict[str, Any]:
    allowed = parameter_names(vehicle)
    owner = f"MuJoCo model {vehicle}"
    for key in params:
        if key not in allowed:
            err = errors.unknown_name(f"parameter of {owner}", key, allowed)
            if key in _NOT_OFFERED:
                err = errors.UnknownNameError(f"{err} ({_NOT_OFFERED[key]})")
            raise err
    out: dict[str, Any] = {}
    for key, val in params.items():
        if key in _KNOBS and _KNOBS[key].size == 1:
            num = coerce_like(0.0, val, name=key, owner=owner)
            if not (num >= 0 if _KNOBS[key].zero_ok else num > 0):
                raise errors.BadParameterError(
                    f"parameter {key!r} of {owner} must be {'>=' if _KNOBS[key].zero_ok else '>'} 0, got {val!r}")
            out[key] = num
    if "solref" in params:
        ref = coerce_like((0.0, 0.0), params["solref"], name="solref", owner=owner)
        if len(ref) != 2 or not (ref[0] > 0 and ref[1] > 0):
            raise errors.BadParameterError(
                f"parameter 'solref' of {owner} must be two numbers (timeconst, dampratio), both > 0, "
                f"got {params['solref']!r}")
        out["solref"] = ref
    if "chassis_com" in params:
        com = coerce_like((0.0, 0.0, 0.0), params["chassis_com"], name="chassis_com", owner=owner)
        if len(com) != 3:
            raise errors.BadParameterError(
                f"parameter 'chassis_com' of {owner} must be three numbers (x, y, z) [m], "
                f"got {params['chassis_com']!r}")
        out["chassis_com"] = com
    if "chassis_inertia" in params:
        inertia = coerce_like((0.0, 0.0, 0.0), params["chassis_inertia"], name="chassis_inertia", owner=owner)
        a = np.asarray(inertia, dtype=float)
        if len(a) != 3 or not (np.all(a > 0) and np.all(a <= a.sum() - a)):
            raise errors.BadParameterError(
                f"parameter 'chassis_inertia' of {owner} must be three principal moments (Ixx, Iyy, Izz) "
                f"[kg m^2], all > 0 and each <= the sum of the other two (a physical body), "
                f"got {params['chassis_inertia']!r}")
        out["chassis_inertia"] = inertia
    lengths = {k: v for k, v in params.items() if k in layout(vehicle).stretch}
    if lengths:
        kin = get_model(vehicle).params(**lengths)  # names, finiteness and > 0, in the kinematic model's words
        out.update({k: getattr(kin, k) for k in lengths})
    return out


def _apply(spec: mujoco.MjSpec, vehicle: str, settings: Mapping[str, Any], path: Path) -> None:
    lay = layout(vehicle)
    floor = spec.geom("floor")
    if floor is None:
        raise MjcfError(f"MJCF file {path} of vehicle {vehicle!r} has no geom 'floor'")
    if "friction" in settings:
        floor.friction[0] = settings["friction"]
    if "solref" in settings:
        timestep = spec.option.timestep
        if settings["solref"][0] < 2 * timestep:
            raise errors.BadParameterError(
                f"parameter 'solref' of MuJoCo model {vehicle} needs timeconst >= 2 * timestep = "
                f"{2 * timestep:g} (MuJoCo would clamp it silently), got {settings['solref'][0]!r}")
        for geom in spec.geoms:
            if geom.contype or geom.conaffinity:
                geom.solref = settings["solref"]
    if "wheel_armature" in settings:
        for name in lay.drive:
            spec.joint(name).armature = settings["wheel_armature"]
    for group, gain, force, kind in ((lay.drive, "wheel_kv", "wheel_force", "velocity"),
                                     (lay.steer, "steer_kp", "steer_force", "position"),
                                     (lay.tiller, "tiller_kp", "tiller_force", "position")):
        for name in group:
            act = spec.actuator(name)
            if gain in settings:
                _set_gain(act, kind, settings[gain])
            if force in settings:
                act.forcerange = [-settings[force], settings[force]]
    for key, stretch in lay.stretch.items():
        if key in settings:
            body = spec.body(stretch.body)
            length = float(np.linalg.norm(spec.site(stretch.end).pos - spec.site(stretch.start).pos))
            _stretch_x(body, settings[key] / length)
    if any(key in settings for key in PAYLOAD):
        _set_payload(spec, settings)


def _set_payload(spec: mujoco.MjSpec, settings: Mapping[str, Any]) -> None:
    """The chassis body's inertial from the payload parameters, as an explicit inertial; what is not
    given keeps the value the compiler derives from the (stretched) geoms: mass and centre of mass as
    they are, the inertia scaled with the mass in its principal frame.  ``payload`` adds its mass to
    the chassis mass (the file's or ``chassis_mass``), at the centre of mass."""
    compiled = spec.compile().body("chassis")   # the geom-derived inertial (the lengths applied)
    mass0 = float(compiled.mass[0])
    mass = float(settings.get("chassis_mass", mass0)) + float(settings.get("payload", 0.0))
    body = spec.body("chassis")
    body.explicitinertial = True
    body.mass = mass
    body.ipos = list(settings.get("chassis_com", compiled.ipos))
    if "chassis_inertia" in settings:
        body.iquat = [1.0, 0.0, 0.0, 0.0]
        body.inertia = list(settings["chassis_inertia"])
    else:
        body.iquat = list(compiled.iquat)
        body.inertia = list(np.asarray(compiled.inertia, dtype=float) * (mass / mass0))
    body.fullinertia = [np.nan] + [0.0] * 5


def _set_gain(act: mujoco.MjsActuator, kind: str, gain: float) -> None:
    """Velocity servo: force = kv (ctrl - qdot); position servo: kp (ctrl - q) - kv qdot, whose kv the
    compiler derives from the actuator's dampratio (biasprm[2] > 0), left as it is."""
    act.gainprm[0] = gain
    if kind == "velocity":
        act.biasprm[2] = -gain
    else:
        act.biasprm[1] = -gain


def _stretch_x(body: mujoco.MjsBody, scale: float) -> None:
    """Scale along x the positions of ``body``'s direct children and its longitudinal boxes (see :class:`Stretch`)."""
    for child in list(body.bodies) + list(body.sites) + list(body.geoms):
        child.pos[0] *= scale
    for geom in body.geoms:
        if geom.type == mujoco.mjtGeom.mjGEOM_BOX and geom.size[0] > geom.size[1]:
            geom.size[0] *= scale


VEHICLE_TEXT = "nh_mujoco_vehicle"
"""Custom text element of a composed robot model (``nh_mujoco.physics.robots``): the vehicle it is bound
to (a robot may have joints beyond its vehicle's)."""


def vehicle_of(model: mujoco.MjModel) -> str:
    """Which vehicle a compiled model is: its :data:`VEHICLE_TEXT`, else from its joint names."""
    text = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, VEHICLE_TEXT)
    if text >= 0:
        adr, size = int(model.text_adr[text]), int(model.text_size[text])
        name = bytes(model.text_data[adr:adr + size - 1]).decode()
        layout(name)                  # an unknown name raises, naming the vehicles
        return name
    joints = tuple(model.joint(i).name for i in range(model.njnt))
    for name, lay in LAYOUTS.items():
        if sorted(joints) == sorted(lay.joints):
            return name
    raise errors.UnknownNameError(
        f"the model's joints {joints} are those of none of the vehicles {', '.join(VEHICLES)}")


def geometry(model: mujoco.MjModel) -> dict[str, float]:
    """Lengths measured from a compiled vehicle model at ``qpos0`` (all joint angles zero) [m].

    Returns a dict with ``wheel_radius`` (of the driven wheels' collision ellipsoids), ``track``
    (between the driven wheels' centres) and, by vehicle: ``l`` / ``l0`` (``ref`` to ``front_axle``),
    ``front_track``; ``d`` / ``l1`` (``hitch`` to ``trailer_axle``), ``trailer_track`` and
    ``hitch_offset`` (``ref`` to ``hitch``; 0 when the hitch is at the rear-axle centre, as the
    kinematic models assume). Keys ``l``, ``d``, ``l0``, ``l1`` are the kinematic model's parameters.
    """
    vehicle = vehicle_of(model)
    lay = LAYOUTS[vehicle]
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)

    def site(name: str) -> np.ndarray:
        xpos: np.ndarray = data.site(name).xpos
        return xpos

    def dist(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.linalg.norm(a - b))

    radii = {float(model.geom(name).size[0]) for name in lay.drive}
    if len(radii) != 1:
        raise MjcfError(f"the driven wheels of {vehicle} have different radii {sorted(radii)}")
    out = {"wheel_radius": radii.pop(), "track": dist(*(data.body(name).xpos for name in lay.drive))}
    for key, stretch in lay.stretch.items():
        out[key] = dist(site(stretch.end), site(stretch.start))
    if lay.steer:
        out["front_track"] = dist(*(data.body(name).xpos for name in lay.steer))
    if lay.hitch:
        out["trailer_track"] = dist(*(data.body(name).xpos for name in _TRAILER_WHEELS))
        out["hitch_offset"] = dist(site("hitch"), site("ref"))
    return out

