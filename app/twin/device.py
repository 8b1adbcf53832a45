"""The physical parameters of an exoskeleton, as data in ``models/twin/<robot>.toml``.

Per joint: the link's mass and capsule radius, the drive's torque limit, reducer friction,
viscous damping, rotor inertia and gear ratio (armature = J·N²), and the servo gains; for the
robot: the drive's gravity torque offset and the end-stop margin. Every field is checked at load;
a bad file is refused with :class:`app.exceptions.ModelFileError` naming the file and the field.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.exceptions import UnknownRobot
from app.model_files import Fields, read_toml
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
    top = Fields(source, read_toml(path))
    top.known(("robot", "source", "servo", "end_stops", "joints"))
    robot = top.value("robot", str)
    if robot != path.stem:
        top.fail("robot", f"got {robot!r}; the file is for {path.stem!r}")
    servo = top.table("servo")
    servo.known(("gravity_feedforward",))
    feedforward = servo.number("gravity_feedforward", 0.0, 1.0)
    stops = top.table("end_stops")
    stops.known(("margin_deg",))
    margin = stops.number("margin_deg", 0.0)
    rows = top.rows("joints")
    if len(rows) != len(joint_names):
        top.fail("joints", f"has {len(rows)} rows; the robot has {len(joint_names)} joints")
    joints = []
    for i, (row, joint_id) in enumerate(zip(rows, joint_names)):
        row.known(("id", *_JOINT_FIELDS))
        if row.value("id", str) != joint_id:
            row.fail("id", f"got {row.value('id')!r}; joint {i + 1} must be {joint_id!r}")
        values = {name: row.number(name, low) if not strict else row.number(name, above=low)
                  for name, (low, strict) in _JOINT_FIELDS.items()}
        joints.append(JointDrive(id=joint_id, **values))
    return DeviceParameters(robot=robot, source=top.value("source", str),
                            joints=tuple(joints), gravity_feedforward=feedforward,
                            end_stop_margin_deg=margin, path=source)
