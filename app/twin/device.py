"""The physical parameters of an exoskeleton, as data in ``models/twin/<robot>.toml``.

Per joint: the link's mass and capsule radius, the drive's torque limit, reducer friction,
viscous damping, rotor inertia and gear ratio (armature = J·N²), and the servo gains; for the
robot: the drive's gravity torque offset and the end-stop margin. Every field is checked at load;
a bad file is refused with :class:`app.exceptions.ModelFileError` naming the file and the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.exceptions import ModelFileError, UnknownRobot
from app.kinematics.model import read_toml
from app.resources import data_dir

TWIN_DIR = data_dir("models") / "twin"


@dataclass(frozen=True)
class JointDrive:
    """One joint's link and drive. Units in the names."""

    id: str
    link_mass_kg: float
    link_radius_m: float
    torque_limit_nm: float
    friction_nm: float
    damping_nm_s_rad: float
    rotor_inertia_kg_m2: float
    gear_ratio: float
    kp_nm_rad: float
    kd_nm_s_rad: float

    @property
    def armature_kg_m2(self) -> float:
        """The rotor inertia reflected through the reducer, J·N² [kg·m²]."""
        return self.rotor_inertia_kg_m2 * self.gear_ratio ** 2


# field -> smallest allowed value (strictly above it when the flag is True)
_JOINT_FIELDS = {"link_mass_kg": (0.0, True), "link_radius_m": (0.0, True),
                 "torque_limit_nm": (0.0, True), "friction_nm": (0.0, False),
                 "damping_nm_s_rad": (0.0, False), "rotor_inertia_kg_m2": (0.0, False),
                 "gear_ratio": (0.0, True), "kp_nm_rad": (0.0, True),
                 "kd_nm_s_rad": (0.0, False)}


@dataclass(frozen=True)
class DeviceParameters:
    """An exoskeleton's physical parameters: ``joints`` in the robot's joint order."""

    robot: str
    source: str
    joints: tuple[JointDrive, ...]
    gravity_feedforward: float
    end_stop_margin_deg: float
    path: str

    def array(self, name: str) -> np.ndarray:
        """One per-joint field as an array (dof,), e.g. ``array("torque_limit_nm")``."""
        return np.array([getattr(j, name) for j in self.joints], dtype=float)


def load_device_parameters(robot, *, twin_dir: Path = TWIN_DIR) -> DeviceParameters:
    """Read and check ``twin_dir/<robot.id>.toml`` for ``robot`` (a loaded Robot)."""
    path = twin_dir / f"{robot.id}.toml"
    if not path.is_file():
        known = sorted(p.stem for p in twin_dir.glob("*.toml"))
        raise UnknownRobot(robot.id, known)
    return parse_device_parameters(path, robot.joint_names)


def parse_device_parameters(path: Path, joint_names: tuple[str, ...]) -> DeviceParameters:
    """Parse one twin parameter file for a robot with ``joint_names``."""
    source = str(path)
    data = read_toml(path)
    _only(source, data, "", {"robot", "source", "servo", "end_stops", "joints"})
    robot = _value(source, data, "robot", str)
    if robot != path.stem:
        raise ModelFileError(source, "robot", f"got {robot!r}; the file is for {path.stem!r}")
    servo = _value(source, data, "servo", dict)
    _only(source, servo, "servo", {"gravity_feedforward"})
    feedforward = _number(source, servo, "gravity_feedforward", "servo", 0.0, False)
    if feedforward > 1.0:
        raise ModelFileError(source, "servo.gravity_feedforward",
                             f"got {feedforward}; must be a fraction from 0 to 1")
    stops = _value(source, data, "end_stops", dict)
    _only(source, stops, "end_stops", {"margin_deg"})
    margin = _number(source, stops, "margin_deg", "end_stops", 0.0, False)
    rows = _value(source, data, "joints", list)
    if len(rows) != len(joint_names):
        raise ModelFileError(source, "joints",
                             f"has {len(rows)} rows; the robot has {len(joint_names)} joints")
    joints = []
    for i, (row, joint_id) in enumerate(zip(rows, joint_names)):
        where = f"joints[{i}]"
        if not isinstance(row, dict):
            raise ModelFileError(source, where, "must be a table")
        _only(source, row, where, {"id", *_JOINT_FIELDS})
        if _value(source, row, "id", str, where) != joint_id:
            raise ModelFileError(source, f"{where}.id",
                                 f"got {row['id']!r}; joint {i + 1} must be {joint_id!r}")
        values = {name: _number(source, row, name, where, low, strict)
                  for name, (low, strict) in _JOINT_FIELDS.items()}
        joints.append(JointDrive(id=joint_id, **values))
    return DeviceParameters(robot=robot, source=_value(source, data, "source", str),
                            joints=tuple(joints), gravity_feedforward=feedforward,
                            end_stop_margin_deg=margin, path=source)


def _name(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def _only(source: str, table: dict, where: str, allowed: set[str]) -> None:
    for key in table:
        if key not in allowed:
            raise ModelFileError(source, _name(where, key),
                                 "unknown field; known: " + ", ".join(sorted(allowed)))


def _value(source: str, table: dict, key: str, kind: type, where: str = ""):
    if key not in table:
        raise ModelFileError(source, _name(where, key), "missing")
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, kind):
        raise ModelFileError(source, _name(where, key),
                             f"got {value!r}; must be {getattr(kind, '__name__', 'a number')}")
    return value


def _number(source: str, table: dict, key: str, where: str, low: float, strict: bool) -> float:
    value = _value(source, table, key, (int, float), where)
    if not math.isfinite(value) or value < low or (strict and value == low):
        bound = f"> {low:g}" if strict else f">= {low:g}"
        raise ModelFileError(source, _name(where, key), f"got {value!r}; must be finite and "
                                                        f"{bound}")
    return float(value)
