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
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

from app.exceptions import ModelFileError, UnknownRobot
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
    humerus_twist: TwistSpec | None = None     # the coupled limit (app.kinematics.twist)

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


def read_toml(path: Path, error: type[ModelFileError] = ModelFileError) -> dict:
    """A model, twin or exercise file's table; ``error`` (naming the file) when it is not
    valid UTF-8 TOML."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise error(str(path), "(file)", f"not valid TOML: {exc}") from None


def parse_model(path: Path) -> RobotModel:
    """Parse one model file; raise :class:`ModelFileError` naming the file and field."""
    source = str(path)
    data = read_toml(path)
    field = _FieldReader(source)
    segments = {name: field.length(data, "segments", name) for name in SEGMENTS}
    rows = field.get(data, "joints", list)
    if not 6 <= len(rows) <= len(JOINT_ORDER):
        raise ModelFileError(source, "joints", f"has {len(rows)} rows; a model has 6 or 7")
    links, joints = [], []
    for i, row in enumerate(rows):
        where = f"joints[{i}]"
        if not isinstance(row, dict):
            raise ModelFileError(source, where, "must be a table")
        joint_id = field.get(row, "id", str, where)
        if joint_id != JOINT_ORDER[i]:
            raise ModelFileError(source, f"{where}.id",
                                 f"got {joint_id!r}; joint {i + 1} must be {JOINT_ORDER[i]!r}")
        d, d_segment = field.length_or_segment(row, "d", where, segments)
        a, a_segment = field.length_or_segment(row, "a", where, segments)
        links.append(DHLink(d=d, a=a, alpha=math.radians(field.number(row, "alpha_deg", where)),
                            d_segment=d_segment, a_segment=a_segment))
        lo, hi = field.number(row, "min_deg", where), field.number(row, "max_deg", where)
        if lo > hi:
            raise ModelFileError(source, f"{where}.min_deg",
                                 f"min_deg {lo} is above max_deg {hi}")
        sign = field.get(row, "anatomical_sign", int, where)
        if sign not in (1, -1):
            raise ModelFileError(source, f"{where}.anatomical_sign", f"got {sign}; must be 1 or -1")
        stop, emergency = (field.number(row, name, where) for name in _DECELERATIONS)
        if not 0 < stop <= emergency:
            raise ModelFileError(source, f"{where}.stop_decel_deg_s2",
                                 f"got {stop} (emergency_decel_deg_s2 {emergency}); must be > 0 "
                                 "and at most the emergency deceleration")
        joints.append(JointSpec(id=joint_id, min_deg=lo, max_deg=hi,
                                anatomical_offset_deg=field.number(row, "anatomical_offset_deg",
                                                                   where),
                                anatomical_sign=sign,
                                limits_source=field.get(row, "limits_source", str, where),
                                stop_decel_deg_s2=stop, emergency_decel_deg_s2=emergency))
    side = field.get(data, "side", str)
    if side not in ("left", "right"):
        raise ModelFileError(source, "side", f"got {side!r}; must be 'left' or 'right'")
    stops = field.get(data, "stops", dict)
    category = field.get(stops, "emergency_category", int, "stops")
    if category not in (0, 1):
        raise ModelFileError(source, "stops.emergency_category",
                             f"got {category}; must be 0 (power off at once) or 1 (brake, "
                             "then power off)")
    return RobotModel(id=field.get(data, "id", str), name=field.get(data, "name", str), side=side,
                      links=tuple(links), joints=tuple(joints), segments_m=segments,
                      default_segments_m=dict(segments), source=source,
                      stops=StopSpec(category, field.get(stops, "source", str, "stops")),
                      humerus_twist=_humerus_twist(field, data))


def _humerus_twist(field: _FieldReader, data: dict) -> TwistSpec:
    """The ``[humerus_twist]`` table: the default anatomical range of the humerus twist
    (internal positive), which a patient's ROM profile may narrow."""
    where = "humerus_twist"
    table = field.get(data, where, dict)
    lo, hi = field.number(table, "min_deg", where), field.number(table, "max_deg", where)
    if not lo < 0 < hi:
        raise ModelFileError(field.source, f"{where}.min_deg",
                             f"got {lo}..{hi}; the range must contain the neutral 0")
    return TwistSpec(min_deg=lo, max_deg=hi,
                     limits_source=field.get(table, "source", str, where))


class _FieldReader:
    """Typed access to a parsed TOML table, with errors naming the file and field."""

    def __init__(self, source: str):
        self.source = source

    def _raw(self, table: dict, key: str, where: str) -> tuple[str, object]:
        name = f"{where}.{key}" if where else key
        if key not in table:
            raise ModelFileError(self.source, name, "missing")
        return name, table[key]

    def get(self, table: dict, key: str, kind: type, where: str = ""):
        name, value = self._raw(table, key, where)
        if isinstance(value, bool) or not isinstance(value, kind):
            raise ModelFileError(self.source, name,
                                 f"got {value!r}; must be of type {kind.__name__}")
        return value

    def number(self, table: dict, key: str, where: str = "") -> float:
        name, value = self._raw(table, key, where)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ModelFileError(self.source, name, f"got {value!r}; must be a number")
        if not math.isfinite(value):
            raise ModelFileError(self.source, name, f"got {value}; must be finite")
        return float(value)

    def length(self, table: dict, section: str, key: str) -> float:
        value = self.number(self.get(table, section, dict), key, section)
        if value <= 0:
            raise ModelFileError(self.source, f"{section}.{key}", f"got {value}; must be > 0")
        return value

    def length_or_segment(self, row: dict, key: str, where: str,
                          segments: dict[str, float]) -> tuple[float, str | None]:
        if isinstance(row.get(key), str):
            segment = row[key]
            if segment not in segments:
                raise ModelFileError(self.source, f"{where}.{key}",
                                     f"got {segment!r}; must be a length in m or one of "
                                     f"{', '.join(SEGMENTS)}")
            return segments[segment], segment
        return self.number(row, key, where), None
