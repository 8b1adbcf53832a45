"""What the supervisor enforces: the patient's ROM ∩ the device limits, caps and thresholds."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from app.envelope import MotionEnvelope
from app.envelope.checker import anatomical_mapping
from app.exceptions import InvalidInput
from app.safety.interaction import interaction_limits_nm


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
    frozen. heartbeat_timeout_s: the console must beat at least this often. stop_decel: the
    deceleration of a protective stop; emergency_decel its ceiling when a limit is near.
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
    emergency_decel: float = math.radians(1000.0)
    twist: Callable[[np.ndarray], np.ndarray] | None = None
    twist_lo: float = -math.inf
    twist_hi: float = math.inf
    anatomical: tuple[np.ndarray, np.ndarray] | None = None
    anatomical_range: tuple[np.ndarray, np.ndarray] | None = None

    def __post_init__(self):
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
                     "heartbeat_timeout_s", "emergency_decel"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidInput(name, value, "a finite number > 0")
        if self.measured_factor < 1:
            raise InvalidInput("measured_factor", self.measured_factor, ">= 1")
        decel = arrays["qdd_max"] if self.stop_decel is None else np.array(self.stop_decel, float)
        if decel.shape != (dof,) or np.any(~np.isfinite(decel) | (decel <= 0)):
            raise InvalidInput("stop_decel", self.stop_decel, "a positive per-joint array")
        arrays["stop_decel"] = decel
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


def limits_for(robot, rom, *, interaction_max_nm, **options) -> SafetyLimits:
    """Limits for ``robot`` under a ROM profile (anatomical ``lo``/``hi`` [rad],
    ``max_velocity`` [rad/s], ``max_acceleration`` [rad/s²], the humerus twist range),
    intersected with the device limits; ``interaction_max_nm`` a number, a mapping or per-joint,
    each within its joint's ceiling (:func:`app.safety.interaction.interaction_limits_nm`);
    ``options`` override the defaults."""
    if isinstance(interaction_max_nm, np.ndarray):
        interaction_max_nm = interaction_max_nm.tolist()
    interaction_max_nm = interaction_limits_nm(robot.joint_names, interaction_max_nm)
    q = robot.q_from_anatomical(np.stack([np.asarray(rom.lo, float), np.asarray(rom.hi, float)]))
    q_lo = np.maximum(q.min(axis=0), robot.q_limits[0])
    q_hi = np.minimum(q.max(axis=0), robot.q_limits[1])
    dof = robot.dof
    anatomical = anatomical_mapping(robot)
    shown = anatomical[0] + anatomical[1] * np.stack([q_lo, q_hi])
    return SafetyLimits(q_lo=q_lo, q_hi=q_hi, qd_max=np.full(dof, float(rom.max_velocity)),
                        qdd_max=np.full(dof, float(rom.max_acceleration)),
                        interaction_max=np.broadcast_to(np.asarray(interaction_max_nm, float),
                                                        (dof,)).copy(),
                        twist=robot.humerus_twist, twist_lo=float(rom.twist_lo),
                        twist_hi=float(rom.twist_hi), anatomical=anatomical,
                        anatomical_range=(shown.min(axis=0), shown.max(axis=0)), **options)
