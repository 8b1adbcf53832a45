"""Robot models as frozen data, read from ``models/<id>.toml``.

A model file holds the standard D-H table, the joint ids in order, the device limits in anatomical
degrees, the per-joint mapping between joint and anatomical angles, the default segment lengths,
which D-H lengths follow them, and how the device stops (per joint stop and emergency
decelerations, the emergency stop's category, their source). Changing a robot never means
changing code. Every field is checked at load; a bad file is refused with a message naming the
file and the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

from app.exceptions import ModelFileError, UnknownRobot
from app.model_files import Fields, read_toml
from app.resources import data_dir

MODELS_DIR = data_dir("models")

JOINT_ORDER = ("shoulder_abduction", "shoulder_flexion", "shoulder_rotation", "elbow_flexion",
               "forearm_rotation", "wrist_flexion", "wrist_deviation")
SEGMENTS = ("upper_arm", "forearm", "hand")
_DECELERATIONS = ("stop_decel_deg_s2", "emergency_decel_deg_s2")



@dataclass(frozen=True)
class DHLink:
    """One standard D-H row, T = Rz(q) Tz(d) Tx(a) Rx(alpha). d, a [m]; alpha [rad].

    ``d_segment`` / ``a_segment`` name the patient segment whose length d / a follows, if any.
    """

    d: float
    a: float
    alpha: float
    d_segment: str | None = None
    a_segment: str | None = None


@dataclass(frozen=True)
class JointSpec:
    """A joint's id, device limits [anatomical deg], its anatomical mapping and the device's
    stop decelerations at this joint [deg/s²] (protective stop; emergency stop).

    anatomical_deg = anatomical_offset_deg + anatomical_sign * q_deg.
    """

    id: str
    min_deg: float
    max_deg: float
    anatomical_offset_deg: float
    anatomical_sign: int
    limits_source: str
    stop_decel_deg_s2: float
    emergency_decel_deg_s2: float


@dataclass(frozen=True)
class TwistSpec:
    """The humerus twist's default range [anatomical deg, internal positive] and its source."""

    min_deg: float
    max_deg: float
    limits_source: str


@dataclass(frozen=True)
class StopSpec:
    """How the device stops (IEC 60204-1): the emergency stop's category (1: brake at the
    joints' ``emergency_decel_deg_s2``, then remove power; 0: remove power at once, for a drive
    that cannot brake) and where the joints' stop decelerations come from."""

    emergency_category: int
    source: str


@dataclass(frozen=True)
class RobotModel:
    """A robot as loaded from its model file; ``segments_m`` are the lengths in use."""

    id: str
    name: str
    side: str
    links: tuple[DHLink, ...]
    joints: tuple[JointSpec, ...]
    segments_m: dict[str, float]
    default_segments_m: dict[str, float]
    source: str
    stops: StopSpec
    humerus_twist: TwistSpec     # the coupled limit (app.kinematics.twist); every file has it

    def with_segments(self, **lengths_m: float) -> RobotModel:
        """The same robot with patient segment lengths [m] (upper_arm, forearm, hand)."""
        segments = dict(self.segments_m)
        for name, value in lengths_m.items():
            if name not in SEGMENTS:
                raise ModelFileError(self.source, f"segments.{name}",
                                     f"unknown segment; known: {', '.join(SEGMENTS)}")
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ModelFileError(self.source, f"segments.{name}",
                                     f"got {value!r}; must be a positive finite length in m")
            segments[name] = float(value)
        links = tuple(replace(link,
                              d=segments[link.d_segment] if link.d_segment else link.d,
                              a=segments[link.a_segment] if link.a_segment else link.a)
                      for link in self.links)
        return replace(self, links=links, segments_m=segments)


def known_robots(models_dir: Path = MODELS_DIR) -> list[str]:
    """Robot ids with a model file, sorted."""
    return sorted(path.stem for path in models_dir.glob("*.toml"))


def load_model(robot_id: str, *, models_dir: Path = MODELS_DIR) -> RobotModel:
    """Read and check ``models_dir/<robot_id>.toml``."""
    path = models_dir / f"{robot_id}.toml"
    if not robot_id.isidentifier() or not path.is_file():
        raise UnknownRobot(robot_id, known_robots(models_dir))
    return parse_model(path)


def parse_model(path: Path) -> RobotModel:
    """Parse one model file; raise :class:`ModelFileError` naming the file and field."""
    source = str(path)
    top = Fields(source, read_toml(path))
    segment_table = top.table("segments")
    segments = {name: segment_table.number(name, above=0.0) for name in SEGMENTS}
    rows = top.rows("joints")
    if not 6 <= len(rows) <= len(JOINT_ORDER):
        top.fail("joints", f"has {len(rows)} rows; a model has 6 or 7")
    links, joints = [], []
    for i, row in enumerate(rows):
        joint_id = row.value("id", str)
        if joint_id != JOINT_ORDER[i]:
            row.fail("id", f"got {joint_id!r}; joint {i + 1} must be {JOINT_ORDER[i]!r}")
        d, d_segment = _length_or_segment(row, "d", segments)
        a, a_segment = _length_or_segment(row, "a", segments)
        links.append(DHLink(d=d, a=a, alpha=math.radians(row.number("alpha_deg")),
                            d_segment=d_segment, a_segment=a_segment))
        lo, hi = row.number("min_deg"), row.number("max_deg")
        if lo > hi:
            row.fail("min_deg", f"min_deg {lo} is above max_deg {hi}")
        sign = row.value("anatomical_sign", int)
        if sign not in (1, -1):
            row.fail("anatomical_sign", f"got {sign}; must be 1 or -1")
        stop, emergency = (row.number(name) for name in _DECELERATIONS)
        if not 0 < stop <= emergency:
            row.fail("stop_decel_deg_s2", f"got {stop} (emergency_decel_deg_s2 {emergency}); "
                                          "must be > 0 and at most the emergency deceleration")
        joints.append(JointSpec(id=joint_id, min_deg=lo, max_deg=hi,
                                anatomical_offset_deg=row.number("anatomical_offset_deg"),
                                anatomical_sign=sign, limits_source=row.value("limits_source", str),
                                stop_decel_deg_s2=stop, emergency_decel_deg_s2=emergency))
    side = top.value("side", str)
    if side not in ("left", "right"):
        top.fail("side", f"got {side!r}; must be 'left' or 'right'")
    stops = top.table("stops")
    category = stops.value("emergency_category", int)
    if category not in (0, 1):
        stops.fail("emergency_category", f"got {category}; must be 0 (power off at once) or 1 "
                                         "(brake, then power off)")
    return RobotModel(id=top.value("id", str), name=top.value("name", str), side=side,
                      links=tuple(links), joints=tuple(joints), segments_m=segments,
                      default_segments_m=dict(segments), source=source,
                      stops=StopSpec(category, stops.value("source", str)),
                      humerus_twist=_humerus_twist(top.table("humerus_twist")))


def _humerus_twist(table: Fields) -> TwistSpec:
    """The ``[humerus_twist]`` table: the default anatomical range of the humerus twist
    (internal positive), which a patient's ROM profile may narrow."""
    lo, hi = table.number("min_deg"), table.number("max_deg")
    if not lo < 0 < hi:
        table.fail("min_deg", f"got {lo}..{hi}; the range must contain the neutral 0")
    return TwistSpec(min_deg=lo, max_deg=hi, limits_source=table.value("source", str))


def _length_or_segment(row: Fields, key: str,
                       segments: dict[str, float]) -> tuple[float, str | None]:
    """A D-H length: metres, or the name of the patient segment it follows."""
    if row.has(key) and isinstance(row.value(key), str):
        segment = row.value(key)
        if segment not in segments:
            row.fail(key, f"got {segment!r}; must be a length in m or one of {', '.join(SEGMENTS)}")
        return segments[segment], segment
    return row.number(key), None
