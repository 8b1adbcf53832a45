"""Keyframe poses for one patient: template postures, or hand targets solved by closed-form IK.

A keyframe's hand target is where its posture puts the hand on the robot's reference arm (the
model's default segment lengths), relative to the trunk (origin at the shoulder centre, axes of the
robot base), scaled by the patient's arm length (upper arm + forearm); its orientation is the
posture's. IK (``robot.ik`` with ``q_ref`` = the previous keyframe, and for a 7-DOF arm the swivel
the posture has on the reference arm) gives every solution within the device limits; the first that
lies inside the ROM limits, within ``MAX_DEVIATION_DEG`` of the posture on every joint (the
template's anatomical intent) and whose forward kinematics really reaches the target is taken. When
there is none the keyframe falls back to its posture, and the report says so.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from app.kinematics import Robot, load_robot
from app.trajectory.rom import RomProfile

_REACH_TOL_M = 1e-6
_ORIENTATION_TOL = 1e-6
_ROM_TOL_RAD = 3e-9
MAX_DEVIATION_DEG = 30.0


class KeyframePose(NamedTuple):
    """q (dof,) [rad] and how it was found: ``"ik"`` or ``"posture"``; ``note`` for reports."""

    q: np.ndarray
    source: str
    note: str


def q_from_posture(robot: Robot, posture_deg: dict[str, float]) -> np.ndarray:
    """Anatomical degrees per joint id (left out: 0, neutral) -> q (dof,) [rad]."""
    anatomical = np.radians([posture_deg.get(j, 0.0) for j in robot.joint_names])
    q: np.ndarray = robot.q_from_anatomical(anatomical)
    return q


def shoulder_centre_m(robot: Robot) -> np.ndarray:
    """The shoulder centre in the base frame [m]: where joint axes 1-3 meet, the origin of
    frame 1, (a1, 0, d1) (both arms' IK requires a1 = 0, so joint 1 does not move it)."""
    first = robot.model.links[0]
    return np.array([first.a, 0.0, first.d])


def arm_length_m(robot: Robot) -> float:
    return float(robot.model.segments_m["upper_arm"] + robot.model.segments_m["forearm"])


class ReferenceHand(NamedTuple):
    """Where a posture puts the hand on the reference arm: relative (3,) = (hand - shoulder
    centre) / arm length; swivel [rad] of the posture (7-DOF arms), else None."""

    relative: np.ndarray
    swivel: float | None


@lru_cache(maxsize=512)
def reference_hand(robot_id: str, posture: tuple[tuple[str, float], ...]) -> ReferenceHand:
    """A template constant: computed once per robot model and posture ((joint, deg) pairs)."""
    reference = load_robot(robot_id)
    q = q_from_posture(reference, dict(posture))
    relative = (reference.fk(q)[:3, 3] - shoulder_centre_m(reference)) / arm_length_m(reference)
    relative.setflags(write=False)
    return ReferenceHand(relative, float(reference.swivel(q)) if reference.dof == 7 else None)


def hand_target(robot: Robot, posture_deg: dict[str, float]) -> tuple[np.ndarray, ReferenceHand]:
    """T_base_hand (4, 4) for the patient's ``robot``: the posture's hand point on the reference
    arm, scaled to this arm; the rotation the posture gives this arm's hand."""
    reference = reference_hand(robot.id, tuple(sorted(posture_deg.items())))
    T = robot.fk(q_from_posture(robot, posture_deg))
    T[:3, 3] = shoulder_centre_m(robot) + arm_length_m(robot) * reference.relative
    return T, reference


def solve_pose(robot: Robot, rom: RomProfile, name: str, posture_deg: dict[str, float], *,
               hand: bool, q_ref: np.ndarray | None) -> KeyframePose:
    """The keyframe's q: IK for its hand target when ``hand`` and a solution qualifies (see the
    module docstring), else the posture. ``q_ref``: the previous keyframe (None: the posture)."""
    q_posture = q_from_posture(robot, posture_deg)
    if not hand:
        return KeyframePose(q_posture, "posture", "")
    T, reference = hand_target(robot, posture_deg)
    solutions = robot.ik(T, swivel=reference.swivel, q_ref=q_posture if q_ref is None else q_ref)
    q_lo, q_hi = rom.q_bounds(robot)
    near = math.radians(MAX_DEVIATION_DEG)
    for q in solutions:
        if np.all(q >= q_lo - _ROM_TOL_RAD) and np.all(q <= q_hi + _ROM_TOL_RAD) \
                and np.all(np.abs(q - q_posture) <= near) and _reaches(robot, q, T):
            return KeyframePose(q, "ik", "")
    where = ", ".join(f"{v:+.3f}" for v in T[:3, 3])
    return KeyframePose(q_posture, "posture",
                        f"{name}: hand target ({where}) m not reachable inside the ROM limits "
                        f"within {MAX_DEVIATION_DEG:g} deg of the template posture "
                        f"({len(solutions)} IK solution(s) within the device limits); the "
                        "template posture is used")


def _reaches(robot: Robot, q: np.ndarray, T: np.ndarray) -> bool:
    reached = robot.fk(q)
    position_error = float(np.linalg.norm(reached[:3, 3] - T[:3, 3]))
    rotation_error = float(np.abs(reached[:3, :3] - T[:3, :3]).max())
    return position_error <= _REACH_TOL_M and rotation_error <= _ORIENTATION_TOL \
        and math.isfinite(position_error)
