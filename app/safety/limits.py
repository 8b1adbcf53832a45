"""What the supervisor enforces: the patient's ROM ∩ the device limits, caps and thresholds."""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Protocol

import numpy as np

from app.envelope import MotionEnvelope
from app.envelope.checker import anatomical_mapping
from app.envelope.readers import RomRanges
from app.exceptions import InvalidInput
from app.safety.interaction import interaction_limits_nm

# The device stop of a robot without its own figures (the model files give each robot's, with
# the reasons): from a 20°/s cap, at rest in 83 ms and 0.83° (protective), 56 ms (emergency).
DEFAULT_STOP_DECEL = math.radians(240.0)         # rad/s²
DEFAULT_EMERGENCY_DECEL = math.radians(360.0)    # rad/s²


@dataclass(frozen=True)
class SafetyLimits:
    """Per-joint limits in joint coordinates (arrays (dof,)): rad, rad/s, rad/s², N·m, s.

    q_lo, q_hi: the allowed range (ROM ∩ device limits); commanded set-points must stay inside it,
    measured angles inside it widened by ``margin`` (tracking lag, sensor noise).
    qd_max: velocity cap, for commands and (times ``measured_factor``) for measurements.
    qdd_max: acceleration cap for commands; measured acceleration (low-passed) may reach
    ``measured_accel_max`` (default the larger of 3 x qdd_max and 5 rad/s²: a runaway joint
    is far beyond it, while quantised velocities and bus jitter of a real drive stay below).
    tracking_max: largest |commanded - measured| angle. interaction_max: largest resistance,
    |interaction torque - the arm's weight| (spasm protection; the raw interaction torque for a
    supervisor without the arm's weight). stale_after_s: the newest sample may be this old.
    frozen_after_s: an encoder that repeats the same value this long while commanded to move is
    frozen. heartbeat_timeout_s: the console must beat at least this often.

    Stops (IEC 60204-1; the device's figures, from the robot's model file through
    :func:`limits_for`, never the patient's comfort cap ``qdd_max``): stop_decel, per joint, the
    deceleration of a protective stop (default ``DEFAULT_STOP_DECEL``); emergency_decel, per
    joint, that of an emergency stop and the ceiling of a protective stop near a limit (default
    ``DEFAULT_EMERGENCY_DECEL``); emergency_category 1 (brake, then remove power) or 0 (remove
    power at once). While braking the supervisor removes power when the measured angle leaves
    the range by more than ``braking_margin`` (default 2 x margin) or the resistance exceeds
    ``interaction_emergency`` (per joint, default 2 x interaction_max).
    twist, twist_lo, twist_hi: the humerus twist ``twist(q)`` [rad] and its range (commanded;
    measured widened by ``margin``). anatomical, anatomical_range: the joints' anatomical
    mapping and range, for messages (see :class:`app.envelope.MotionEnvelope`).
    """

    q_lo: np.ndarray
    q_hi: np.ndarray
    qd_max: np.ndarray
    qdd_max: np.ndarray
    interaction_max: np.ndarray
    margin: float = math.radians(2.0)
    tracking_max: float = math.radians(5.0)
    measured_factor: float = 1.5
    measured_accel_max: np.ndarray | None = None
    stale_after_s: float = 0.005
    frozen_after_s: float = 0.05
    heartbeat_timeout_s: float = 0.2
    stop_decel: np.ndarray | None = None
    emergency_decel: np.ndarray | float | None = None
    emergency_category: int = 1
    interaction_emergency: np.ndarray | None = None
    braking_margin: float | None = None
    twist: Callable[[np.ndarray], np.ndarray] | None = None
    twist_lo: float = -math.inf
    twist_hi: float = math.inf
    anatomical: tuple[np.ndarray, np.ndarray] | None = None
    anatomical_range: tuple[np.ndarray, np.ndarray] | None = None

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("q_lo", "q_hi", "qd_max", "qdd_max", "interaction_max"):
            value = np.array(getattr(self, name), dtype=float)
            if value.ndim != 1 or not np.all(np.isfinite(value)):
                raise InvalidInput(name, getattr(self, name), "a finite per-joint array")
            arrays[name] = value
        dof = len(arrays["q_lo"])
        if any(len(v) != dof for v in arrays.values()):
            raise InvalidInput("limits", {k: len(v) for k, v in arrays.items()},
                               f"the same number of joints ({dof}) for every limit")
        if np.any(arrays["q_lo"] > arrays["q_hi"]):
            j = int(np.argmax(arrays["q_lo"] > arrays["q_hi"]))
            raise InvalidInput(f"q_lo[{j}]", float(arrays["q_lo"][j]), "<= q_hi")
        for name in ("qd_max", "qdd_max", "interaction_max"):
            if np.any(arrays[name] <= 0):
                raise InvalidInput(name, arrays[name].tolist(), "> 0 for every joint")
        for name in ("margin", "tracking_max", "stale_after_s", "frozen_after_s",
                     "heartbeat_timeout_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidInput(name, value, "a finite number > 0")
        if self.measured_factor < 1:
            raise InvalidInput("measured_factor", self.measured_factor, ">= 1")
        for name, default in (("stop_decel", DEFAULT_STOP_DECEL),
                              ("emergency_decel", DEFAULT_EMERGENCY_DECEL),
                              ("interaction_emergency", 2.0 * arrays["interaction_max"])):
            given = getattr(self, name)
            value = np.array(default if given is None else given, float)
            if value.ndim == 0:
                value = np.full(dof, float(value))
            if value.shape != (dof,) or not np.all(np.isfinite(value) & (value > 0)):
                raise InvalidInput(name, given, f"a positive number or {dof} per-joint values")
            arrays[name] = value
        if np.any(~(arrays["emergency_decel"] >= arrays["stop_decel"])):
            raise InvalidInput("emergency_decel", arrays["emergency_decel"].tolist(),
                               f">= stop_decel {arrays['stop_decel'].tolist()} at every joint")
        if np.any(~(arrays["interaction_emergency"] >= arrays["interaction_max"])):
            raise InvalidInput("interaction_emergency", arrays["interaction_emergency"].tolist(),
                               f">= interaction_max {arrays['interaction_max'].tolist()}")
        if self.emergency_category not in (0, 1):
            raise InvalidInput("emergency_category", self.emergency_category, "0 or 1")
        braking_margin = 2.0 * self.margin if self.braking_margin is None else self.braking_margin
        if not (math.isfinite(braking_margin) and braking_margin >= self.margin):
            raise InvalidInput("braking_margin", self.braking_margin, f">= margin {self.margin}")
        object.__setattr__(self, "braking_margin", float(braking_margin))
        accel = (np.maximum(3.0 * arrays["qdd_max"], 5.0) if self.measured_accel_max is None
                 else np.broadcast_to(np.array(self.measured_accel_max, float), (dof,)).copy())
        if np.any(~np.isfinite(accel) | (accel <= 0)):
            raise InvalidInput("measured_accel_max", self.measured_accel_max,
                               "a positive number or per-joint array [rad/s²]")
        arrays["measured_accel_max"] = accel
        if not self.twist_lo <= self.twist_hi:              # NaN fails too
            raise InvalidInput("twist_lo", self.twist_lo, f"<= twist_hi ({self.twist_hi})")
        for name, value in arrays.items():
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def dof(self) -> int:
        return len(self.q_lo)

    def envelope(self, joint_names: tuple[str, ...], *, measured: bool = False
                 ) -> MotionEnvelope:
        """What the set-points may reach (angles, twist, caps), or with ``measured`` what the
        measurements may (widened by the margin and the measured factor)."""
        envelope = MotionEnvelope(tuple(joint_names), self.q_lo, self.q_hi, self.qd_max,
                                  self.qdd_max, self.twist, self.twist_lo, self.twist_hi,
                                  self.anatomical, self.anatomical_range,
                                  label="ROM limits" if self.anatomical else "the limits")
        if measured:
            return envelope.widened(self.margin, speed_factor=self.measured_factor)
        return envelope


class _JointStops(Protocol):
    @property
    def stop_decel_deg_s2(self) -> float: ...
    @property
    def emergency_decel_deg_s2(self) -> float: ...


class _StopCategory(Protocol):
    @property
    def emergency_category(self) -> int: ...


class _RobotModel(Protocol):
    @property
    def joints(self) -> Sequence[_JointStops]: ...
    @property
    def stops(self) -> _StopCategory: ...


class LimitedRobot(Protocol):
    """What :func:`limits_for` reads of a robot: an :class:`app.kinematics.Robot`, described
    here because kinematics sits in the safety's own layer (no import between them)."""

    @property
    def joint_names(self) -> Sequence[str]: ...
    @property
    def dof(self) -> int: ...
    @property
    def q_limits(self) -> np.ndarray: ...
    @property
    def model(self) -> _RobotModel: ...
    @property
    def humerus_twist(self) -> Callable[[np.ndarray], np.ndarray]: ...
    def q_from_anatomical(self, anatomical: np.ndarray) -> np.ndarray: ...
    def anatomical_from_q(self, q: np.ndarray) -> np.ndarray: ...


# What limits_for reads of a ROM profile (an app.trajectory.RomProfile, a layer above): the
# ranges and caps the envelope describes.
LimitedRom = RomRanges


def limits_for(robot: LimitedRobot, rom: LimitedRom, *,
               interaction_max_nm: float | Mapping[str, float] | Sequence[float] | np.ndarray
               | None,
               **options: Any) -> SafetyLimits:
    """Limits for ``robot`` under a ROM profile (anatomical ``lo``/``hi`` [rad],
    ``max_velocity`` [rad/s], ``max_acceleration`` [rad/s²], the humerus twist range),
    intersected with the device limits; ``interaction_max_nm`` a number, a mapping or per-joint,
    each within its joint's ceiling (:func:`app.safety.interaction.interaction_limits_nm`); the
    stop decelerations and category are the robot model's; ``options`` override the defaults
    (any field of :class:`SafetyLimits`, which checks them: hence ``Any``)."""
    given = interaction_max_nm.tolist() if isinstance(interaction_max_nm, np.ndarray) \
        else interaction_max_nm
    per_joint_nm = interaction_limits_nm(robot.joint_names, given)
    q = robot.q_from_anatomical(np.stack([np.asarray(rom.lo, float), np.asarray(rom.hi, float)]))
    q_lo = np.maximum(q.min(axis=0), robot.q_limits[0])
    q_hi = np.minimum(q.max(axis=0), robot.q_limits[1])
    dof = robot.dof
    anatomical = anatomical_mapping(robot)
    shown = anatomical[0] + anatomical[1] * np.stack([q_lo, q_hi])
    stops = {"stop_decel": np.radians([j.stop_decel_deg_s2 for j in robot.model.joints]),
             "emergency_decel": np.radians([j.emergency_decel_deg_s2
                                            for j in robot.model.joints]),
             "emergency_category": robot.model.stops.emergency_category}
    options = {**stops, **options}
    return SafetyLimits(q_lo=q_lo, q_hi=q_hi, qd_max=np.full(dof, float(rom.max_velocity)),
                        qdd_max=np.full(dof, float(rom.max_acceleration)),
                        interaction_max=np.broadcast_to(np.asarray(per_joint_nm, float),
                                                        (dof,)).copy(),
                        twist=robot.humerus_twist, twist_lo=float(rom.twist_lo),
                        twist_hi=float(rom.twist_hi), anatomical=anatomical,
                        anatomical_range=(shown.min(axis=0), shown.max(axis=0)), **options)
