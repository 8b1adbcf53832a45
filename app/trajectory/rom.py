"""A patient's range-of-motion profile on one robot: joint ranges and velocity/acceleration caps.

Ranges are anatomical (goniometric) angles. A joint the clinician leaves out keeps the device's
range; a range given must lie within the device limits (a bound beyond them is refused, never
clipped) and have min <= max. The caps apply to every joint, in joint coordinates (the anatomical
mapping only flips signs, so speeds are the same in both).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Mapping
from typing import Any

import numpy as np

from app.kinematics import Robot
from app.exceptions import InvalidInput

DEFAULT_MAX_VELOCITY_DEG_S = 20.0       # BRIEF §5: passive ROM training runs at 10-20 deg/s
DEFAULT_MAX_ACCELERATION_DEG_S2 = 40.0  # ours: a 20 deg move at 20 deg/s peaks at 33 deg/s²
CEILING_VELOCITY_DEG_S = 180.0          # our ceiling for any prescription (the stretch-reflex
CEILING_ACCELERATION_DEG_S2 = 1000.0    # test runs at 100 deg/s)
_BOUND_TOL_DEG = 1e-7


@dataclass(frozen=True, eq=False)
class RomProfile:
    """Allowed motion: lo, hi (dof,) anatomical [rad] per joint, within the device limits;
    max_velocity [rad/s] and max_acceleration [rad/s²] for every joint; the humerus twist
    (:mod:`app.kinematics.twist`, internal positive) within twist_lo..twist_hi [rad], by
    default the model's anatomical range (AAOS: external 90°, internal 70°). ``given`` names
    what the clinician set (joint ids, and ``humerus_twist``)."""

    robot_id: str
    joint_names: tuple[str, ...]
    lo: np.ndarray
    hi: np.ndarray
    max_velocity: float
    max_acceleration: float
    given: tuple[str, ...] = ()
    twist_lo: float = -math.inf
    twist_hi: float = math.inf

    @classmethod
    def for_robot(cls, robot: Robot, joints_deg: Mapping[str, object] | None = None, *,
                  max_velocity_deg_s: float = DEFAULT_MAX_VELOCITY_DEG_S,
                  max_acceleration_deg_s2: float = DEFAULT_MAX_ACCELERATION_DEG_S2,
                  humerus_twist_deg: object = None) -> RomProfile:
        """``joints_deg`` maps joint id -> (min_deg, max_deg) or {"min_deg", "max_deg"};
        ``humerus_twist_deg`` the same for the twist (None: the model's default range)."""
        specs = {j.id: j for j in robot.model.joints}
        lo = np.array([j.min_deg for j in robot.model.joints], dtype=float)
        hi = np.array([j.max_deg for j in robot.model.joints], dtype=float)
        given = []
        for joint, bounds in (joints_deg or {}).items():
            if joint not in specs:
                raise InvalidInput("rom.joints", joint,
                                   f"joint ids of {robot.id}: " + ", ".join(specs))
            j_lo, j_hi = _bounds(joint, bounds)
            spec = specs[joint]
            for name, value in (("min_deg", j_lo), ("max_deg", j_hi)):
                if not spec.min_deg - _BOUND_TOL_DEG <= value <= spec.max_deg + _BOUND_TOL_DEG:
                    raise InvalidInput(f"rom.{joint}.{name}", value,
                                       f"within the device limits of {robot.id}, "
                                       f"{spec.min_deg:g}..{spec.max_deg:g} deg")
            if j_lo > j_hi:
                raise InvalidInput(f"rom.{joint}", {"min_deg": j_lo, "max_deg": j_hi},
                                   "min_deg <= max_deg")
            i = robot.joint_names.index(joint)
            lo[i], hi[i] = max(j_lo, spec.min_deg), min(j_hi, spec.max_deg)
            given.append(joint)
        v = _cap("rom.max_velocity_deg_s", max_velocity_deg_s, CEILING_VELOCITY_DEG_S, "deg/s")
        a = _cap("rom.max_acceleration_deg_s2", max_acceleration_deg_s2,
                 CEILING_ACCELERATION_DEG_S2, "deg/s²")
        twist = robot.model.humerus_twist
        t_lo, t_hi = twist.min_deg, twist.max_deg
        if humerus_twist_deg is not None:
            t_lo, t_hi = _bounds("humerus_twist", humerus_twist_deg)
            for name, value in (("min_deg", t_lo), ("max_deg", t_hi)):
                if not twist.min_deg - _BOUND_TOL_DEG <= value <= twist.max_deg + _BOUND_TOL_DEG:
                    raise InvalidInput(f"rom.humerus_twist.{name}", value,
                                       f"within the anatomical twist range "
                                       f"{twist.min_deg:g}..{twist.max_deg:g} deg (internal "
                                       "positive; a ROM narrows it, never widens it)")
            if t_lo > t_hi:
                raise InvalidInput("rom.humerus_twist", {"min_deg": t_lo, "max_deg": t_hi},
                                   "min_deg <= max_deg")
            t_lo, t_hi = max(t_lo, twist.min_deg), min(t_hi, twist.max_deg)
            given.append("humerus_twist")
        return cls(robot.id, robot.joint_names, np.radians(lo), np.radians(hi), math.radians(v),
                   math.radians(a), tuple(given), math.radians(t_lo), math.radians(t_hi))

    @classmethod
    def from_document(cls, robot: Robot, document: Mapping[str, object]) -> RomProfile:
        """The REST shape ``{robot?, joints: {id: {min_deg, max_deg}}, max_velocity_deg_s?,
        max_acceleration_deg_s2?}``."""
        if not isinstance(document, Mapping):
            raise InvalidInput("rom", type(document).__name__, "an object")
        unknown = set(document) - {"robot", "joints", "max_velocity_deg_s",
                                   "max_acceleration_deg_s2", "humerus_twist"}
        if unknown:
            raise InvalidInput("rom", sorted(unknown)[0], "robot, joints, max_velocity_deg_s, "
                                                          "max_acceleration_deg_s2, humerus_twist")
        if document.get("robot", robot.id) != robot.id:
            raise InvalidInput("rom.robot", document["robot"], f"{robot.id!r}")
        joints = document.get("joints") or {}
        if not isinstance(joints, Mapping):
            raise InvalidInput("rom.joints", type(joints).__name__, "an object of joint ids")
        # for_robot checks the caps (finite, > 0, under the ceiling) whatever the document holds
        velocity = document.get("max_velocity_deg_s", DEFAULT_MAX_VELOCITY_DEG_S)
        acceleration = document.get("max_acceleration_deg_s2", DEFAULT_MAX_ACCELERATION_DEG_S2)
        return cls.for_robot(robot, joints, humerus_twist_deg=document.get("humerus_twist"),
                             max_velocity_deg_s=velocity,  # type: ignore[arg-type]
                             max_acceleration_deg_s2=acceleration)  # type: ignore[arg-type]

    @property
    def lo_deg(self) -> np.ndarray:
        lo: np.ndarray = np.degrees(self.lo)
        return lo

    @property
    def hi_deg(self) -> np.ndarray:
        hi: np.ndarray = np.degrees(self.hi)
        return hi

    def q_bounds(self, robot: Robot) -> np.ndarray:
        """(2, dof) the same ranges in joint coordinates [rad], row 0 min, row 1 max."""
        return np.sort(robot.q_from_anatomical(np.stack([self.lo, self.hi])), axis=0)

    def to_document(self) -> dict[str, Any]:
        """The REST/JSON shape, degrees."""
        return {"robot": self.robot_id,
                "joints": {j: {"min_deg": float(lo), "max_deg": float(hi)}
                           for j, lo, hi in zip(self.joint_names, self.lo_deg, self.hi_deg)},
                "max_velocity_deg_s": math.degrees(self.max_velocity),
                "max_acceleration_deg_s2": math.degrees(self.max_acceleration),
                "humerus_twist": {"min_deg": math.degrees(self.twist_lo),
                                  "max_deg": math.degrees(self.twist_hi)}}


def _bounds(joint: str, bounds: object) -> tuple[float, float]:
    if isinstance(bounds, Mapping):
        missing = {"min_deg", "max_deg"} - set(bounds)
        if missing:
            raise InvalidInput(f"rom.{joint}", dict(bounds), "an object with min_deg and max_deg")
        pair = (bounds["min_deg"], bounds["max_deg"])
    elif isinstance(bounds, (tuple, list)) and len(bounds) == 2:
        pair = tuple(bounds)
    else:
        raise InvalidInput(f"rom.{joint}", bounds, "(min_deg, max_deg)")
    for name, value in zip(("min_deg", "max_deg"), pair):
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise InvalidInput(f"rom.{joint}.{name}", value, "a finite number of degrees")
    return float(pair[0]), float(pair[1])


def _cap(field: str, value: object, ceiling: float, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or not 0 < value <= ceiling:
        raise InvalidInput(field, value, f"a number > 0 and <= {ceiling:g} {unit}")
    return float(value)
