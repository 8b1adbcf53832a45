"""Site files: which drive moves which joint, in ``models/drives/<robot>.toml``.

A site file names the drives' object dictionary (EDS), the SYNC rate, the heartbeat periods of
the console and of the drives, the quick-stop deceleration, and per joint (in the robot's joint
order) the node id and the unit conversion. Every field is checked at load; a bad file is refused
with a message naming the file and the field, and what would be valid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from app.drives.profiles import DriveProfile, ProfileFileError, load_profile, profile_names
from app.drives.units import DriveUnits, JointUnits
from app.exceptions import InvalidInput, ModelFileError
from app.model_files import Fields, read_fields
from app.resources import data_dir

DRIVES_DIR = data_dir("models") / "drives"
CAN_BITRATES = (10_000, 20_000, 50_000, 125_000, 250_000, 500_000, 800_000, 1_000_000)
_TOP = ("robot", "eds", "sync_rate_hz", "bitrate", "master_node_id", "master_heartbeat_ms",
        "master_heartbeat_timeout_ms", "drive_heartbeat_ms", "drive_heartbeat_timeout_ms",
        "quick_stop_decel_deg_s2", "following_error_window_deg", "following_error_timeout_ms",
        "sync_echo_timeout_ms", "profile", "max_velocity_deg_s", "max_acceleration_deg_s2",
        "joints")
_JOINT = ("id", "node_id", "encoder", "brake", "counts_per_rev", "gear_ratio", "direction",
          "zero_offset_counts", "rated_torque_nm")
_UNIT_FIELDS = _JOINT[4:]
ENCODERS = ("absolute", "incremental")


class SiteFileError(ModelFileError):
    """A drive site file is malformed; the message names the file and the field."""


@dataclass(frozen=True)
class JointDrive:
    """The drive of one joint: its CANopen node id and its units; ``encoder`` 'absolute' or
    'incremental' (an incremental one reads an arbitrary count at power-up and must be
    referenced before the joint may be enabled); ``brake``: a holding brake is fitted (without
    one the joint falls under gravity when its power is removed)."""

    joint: str
    node_id: int
    units: JointUnits
    encoder: str = "absolute"
    brake: bool = True


@dataclass(frozen=True)
class DriveSite:
    """A robot's drives as loaded from its site file. Heartbeat times in ms (as on the bus);
    quick_stop_decel [rad/s²] at the joint."""

    robot: str
    eds_path: Path
    sync_rate_hz: float
    bitrate: int
    master_node_id: int
    master_heartbeat_ms: int
    master_heartbeat_timeout_ms: int
    drive_heartbeat_ms: int
    drive_heartbeat_timeout_ms: int
    quick_stop_decel: float
    joints: tuple[JointDrive, ...]
    source: str
    following_error_window: float = math.inf    # [rad] at the joint (0x6065)
    following_error_timeout_ms: int = 0         # 0x6066
    sync_echo_timeout_ms: float = 20.0          # the transmit path's watchdog (see cycle.py)
    profile: DriveProfile | None = None         # the vendor's unit objects and limits
    max_velocity: float = math.inf              # [rad/s] at the joint (0x607F and the like)
    max_acceleration: float = math.inf          # [rad/s²] at the joint (0x60C5, 0x60C6)

    @property
    def period_s(self) -> float:
        return 1.0 / self.sync_rate_hz

    @property
    def units(self) -> DriveUnits:
        return self.drive_units([j.units for j in self.joints])

    def drive_units(self, joints: list[JointUnits]) -> DriveUnits:
        """The conversions of ``joints`` (one JointUnits per drive, e.g. referenced), velocity
        words (0x606C) in the profile's unit."""
        profile = self.profile
        words = None if profile is None else [profile.counts_s_per_velocity_word(j)
                                              for j in joints]
        return DriveUnits(joints, counts_s_per_velocity_word=words)

    @property
    def node_ids(self) -> tuple[int, ...]:
        return tuple(j.node_id for j in self.joints)


def interpolation_period(period_s: float) -> tuple[int, int]:
    """0x60C2 (value, index): period = value * 10**index s, value 1..255, index -3..-6."""
    for index in (-3, -4, -5, -6):
        value = period_s / 10.0**index
        if abs(value - round(value)) <= 1e-6 * value and 1 <= round(value) <= 255:
            return round(value), index
    raise ValueError(f"a period of {period_s * 1e3:.4f} ms is no whole number of ms, 100 µs, "
                     "10 µs or µs within 1..255 of them")


def load_site(robot, path: str | Path | None = None) -> DriveSite:
    """The site file of ``robot`` (a loaded Robot): ``path`` or models/drives/<robot.id>.toml."""
    path = Path(path) if path is not None else DRIVES_DIR / f"{robot.id}.toml"
    source = str(path)
    field = read_fields(path, SiteFileError, f"no site file for robot {robot.id!r}; create it "
                        "(see models/drives/ for examples)", _TOP)
    if field.data.get("robot") != robot.id:
        field.fail("robot", f"got {field.data.get('robot')!r}; this file is read for robot "
                            f"{robot.id!r}")
    eds_path = (path.parent / field.text("eds")).resolve()
    if not eds_path.is_file():
        raise SiteFileError(source, "eds", f"no file {eds_path}")
    rate = field.number("sync_rate_hz", 1.0, 1000.0)
    try:
        interpolation_period(1.0 / rate)
    except ValueError as exc:
        raise SiteFileError(source, "sync_rate_hz", f"{rate:g} Hz: the drives' interpolation "
                            f"period (0x60C2) cannot hold it: {exc}; 250, 500 or 1000 Hz "
                            "can") from None
    bitrate = field.integer("bitrate", 10_000, 1_000_000)
    if bitrate not in CAN_BITRATES:
        raise SiteFileError(source, "bitrate", f"got {bitrate}; one of {CAN_BITRATES}")
    master = field.integer("master_node_id", 1, 127)
    heartbeats = {name: field.integer(name, 1, 65535) for name in _TOP[5:9]}
    for period, timeout in (("master_heartbeat_ms", "master_heartbeat_timeout_ms"),
                            ("drive_heartbeat_ms", "drive_heartbeat_timeout_ms")):
        if heartbeats[timeout] <= heartbeats[period]:
            raise SiteFileError(source, timeout, f"got {heartbeats[timeout]} ms; must be longer "
                                f"than {period} ({heartbeats[period]} ms)")
    decel = math.radians(field.number("quick_stop_decel_deg_s2", 1e-6, math.inf))
    window = math.radians(field.number("following_error_window_deg", 0.01, 90.0))
    window_ms = field.integer("following_error_timeout_ms", 0, 65535)
    # At least two periods (the bus's own bound), at most the drives' own console timeout.
    echo_ms = field.number("sync_echo_timeout_ms", 2e3 / rate,
                           heartbeats["master_heartbeat_timeout_ms"])
    profile = _profile(field, eds_path)
    max_velocity = math.radians(field.number("max_velocity_deg_s", 1.0, 3600.0))
    max_acceleration = math.radians(field.number("max_acceleration_deg_s2",
                                                 math.degrees(decel), 1e6))
    joints = _joints(field, robot, master)
    return DriveSite(robot.id, eds_path, rate, bitrate, master, heartbeats["master_heartbeat_ms"],
                     heartbeats["master_heartbeat_timeout_ms"], heartbeats["drive_heartbeat_ms"],
                     heartbeats["drive_heartbeat_timeout_ms"], decel, joints, source,
                     window, window_ms, echo_ms, profile, max_velocity, max_acceleration)


def _profile(field: Fields, eds_path: Path) -> DriveProfile:
    """The site's drive profile; every object it writes must be in the site's EDS."""
    import canopen     # the EDS reader; imported here: the site file is read without a bus

    name = field.text("profile")
    try:
        profile = load_profile(name)
    except ProfileFileError as exc:
        field.fail("profile", f"got {name!r}: {exc}; shipped: {', '.join(profile_names())}")
    od = canopen.import_od(str(eds_path))
    for obj in profile.objects:
        entry = od.get(obj.index)
        if entry is None or (obj.subindex is not None and obj.subindex not in entry):
            field.fail("profile", f"profile {name!r} writes {obj.where} ({obj.name}), which "
                                  f"{eds_path.name} does not have; name the drives' own EDS")
    return profile


def _joints(field: Fields, robot, master: int) -> tuple[JointDrive, ...]:
    rows = field.data.get("joints")
    if not isinstance(rows, list) or len(rows) != robot.dof:
        field.fail("joints", f"need one [[joints]] table per joint of {robot.id} ({robot.dof}), "
                             f"in its order: {', '.join(robot.joint_names)}")
    joints, seen = [], {}
    for k, (row, name) in enumerate(zip(field.rows("joints"), robot.joint_names)):
        row.known(_JOINT)
        if row.data.get("id") != name:
            row.fail("id", f"got {row.data.get('id')!r}; joint {k} of {robot.id} is {name!r}")
        node_id = row.integer("node_id", 1, 127)
        if node_id == master or node_id in seen:
            other = "the console (master_node_id)" if node_id == master else seen[node_id]
            row.fail("node_id", f"node {node_id} is already {other}; node ids must be unique")
        seen[node_id] = name
        encoder = row.value("encoder")
        if encoder not in ENCODERS:
            row.fail("encoder", f"got {encoder!r}; one of {', '.join(ENCODERS)}")
        brake = row.value("brake")
        if not isinstance(brake, bool):
            row.fail("brake", f"got {brake!r}; true or false")
        try:
            units = JointUnits(**{n: row.value(n) for n in _UNIT_FIELDS})
        except InvalidInput as exc:
            row.fail(exc.field, f"got {exc.value!r}; allowed: {exc.allowed}")
        joints.append(JointDrive(name, node_id, units, encoder, brake))
    return tuple(joints)
