"""One posture of a patient's arm on a robot, checked by the one limit checker: what the
composer's sliders ask the 3D view to show."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from app.envelope import MotionEnvelope
from app.exceptions import InvalidInput
from app.kinematics import Robot
from app.trajectory import RomProfile


def q_from_posture(robot: Robot, rom: RomProfile, posture_deg: Mapping[str, object], *,
                   field: str = "posture_deg") -> NDArray[np.float64]:
    """Anatomical degrees per joint id (a joint left out: neutral, 0°) -> q (dof,) [rad].

    Raises :class:`InvalidInput` for an unknown joint id or a non-number, and the envelope's
    :class:`LimitViolation` naming the joint (or ``humerus_twist``) when the posture leaves the
    patient's ROM ``rom`` (which lies within the device limits)."""
    angles = np.zeros(robot.dof)
    for joint, value in posture_deg.items():
        if joint not in robot.joint_names:
            raise InvalidInput(field, joint, f"joint ids of {robot.id}: "
                               + ", ".join(robot.joint_names))
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                not math.isfinite(value):
            raise InvalidInput(f"{field}.{joint}", value, "a finite number of degrees")
        angles[robot.joint_names.index(joint)] = math.radians(float(value))
    q = robot.q_from_anatomical(angles)
    MotionEnvelope.for_rom(robot, rom).check(None, q[None, :])
    return q
