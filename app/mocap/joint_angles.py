"""Joint angles from the arm's paths: the robot's closed-form IK frame by frame.

Per frame the arm is rebuilt with the fitted segment lengths along the measured directions
(shoulder centre -> elbow -> wrist), the hand oriented by the forearm's styloid axis and the
hand marker (exo6, without wrist deviation, takes the hand's direction in its flexion plane),
and the robot's hand pose solved in closed form; exo7's elbow circle is picked by the swivel
angle of the measured elbow (from the epicondyle axis while the elbow is nearly straight, where
the elbow's place on its circle is not defined by positions). Every branch is solved without the
device limits, so a capture beyond them is measured, not lost; each frame takes the branch
nearest the previous frame's (continuity; the first frame's nearest the neutral posture).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.kinematics import Robot
from app.kinematics.ik import ClosedFormIK, circle_basis
from app.kinematics.vectors import ArrayMath
from app.mocap.landmarks import ELBOW_FRAME, landmarks_base, neutral_q, shoulder_centre_m
from app.mocap.segment_frames import ArmPaths

_STRAIGHT_BEND_RAD = math.radians(20.0)   # below it the swivel comes from the epicondyle axis


@dataclass(frozen=True, eq=False)
class JointAngles:
    """q (n, dof) [rad]; reached (n,) a solution existed; within (n, dof) inside the device
    limits; segments_m the fitted lengths."""

    q: NDArray[np.float64]
    reached: NDArray[np.bool_]
    within: NDArray[np.bool_]
    segments_m: dict[str, float]


def fitted_segments(arm: ArmPaths, default_hand_m: float) -> dict[str, float]:
    """Segment lengths [m] from the paths (medians over the frames)."""
    upper = float(np.median(np.linalg.norm(arm.elbow, axis=1)))
    forearm = float(np.median(np.linalg.norm(arm.wrist - arm.elbow, axis=1)))
    hand = default_hand_m if arm.hand is None else \
        float(np.median(np.linalg.norm(arm.hand - arm.wrist, axis=1)))
    return {"upper_arm": upper, "forearm": forearm, "hand": hand}


def solve_joint_angles(robot: Robot, arm: ArmPaths) -> JointAngles:
    """The arm's paths -> joint angles of ``robot`` (already fitted to the segments)."""
    lengths = robot.model.segments_m
    centre = shoulder_centre_m(robot)
    up = _unit(arm.elbow)
    elbow = centre + lengths["upper_arm"] * up
    fore = _unit(arm.wrist - arm.elbow)
    wrist = elbow + lengths["forearm"] * fore
    R_anat = _hand_frames(fore, arm.radial_axis,
                          None if arm.hand is None else _unit(arm.hand - arm.wrist),
                          deviation=robot.dof == 7)
    calibration, offset = _calibration(robot)
    R = R_anat @ calibration
    T = np.zeros((len(up), 4, 4))
    T[:, :3, :3] = R
    T[:, :3, 3] = wrist + R @ offset
    T[:, 3, 3] = 1.0
    solver = _unbounded_solver(robot)
    swivel = _swivel(robot, centre, elbow, wrist, arm.elbow_axis) if robot.dof == 7 else None
    ref = np.broadcast_to(neutral_q(robot), (len(T), robot.dof))
    batch = solver.solve(T, swivel=swivel, q_ref=ref)
    q, reached = _continuous(batch.q, batch.valid, neutral_q(robot))
    lo, hi = robot.q_limits
    within = (q >= lo - 1e-9) & (q <= hi + 1e-9)
    return JointAngles(q, reached, within, dict(lengths))


def _hand_frames(fore: NDArray[np.float64], radial: NDArray[np.float64],
                 hand_dir: NDArray[np.float64] | None, *,
                 deviation: bool) -> NDArray[np.float64]:
    """(n, 3, 3) the anatomical hand frame: y toward the wrist (proximal), z radial."""
    z_fore = _unit(radial - np.sum(radial * fore, axis=1, keepdims=True) * fore)
    if hand_dir is None:
        y = -fore
        z = z_fore
    elif deviation:
        y = -hand_dir
        z = _unit(z_fore - np.sum(z_fore * y, axis=1, keepdims=True) * y)
    else:                      # exo6 flexes about the styloid axis only: the hand in that plane
        y = _unit(-hand_dir + np.sum(hand_dir * z_fore, axis=1, keepdims=True) * z_fore)
        z = z_fore
    return np.stack([np.cross(y, z), y, z], axis=-1)


def _calibration(robot: Robot) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """R_anat_hand -> R_robot_hand (3, 3) and the hand point from the wrist centre in the
    robot's hand frame (3,), both from the landmark model at the neutral posture."""
    q0 = neutral_q(robot)
    frames = robot.frames(q0)
    marks = landmarks_base(robot, q0[None])
    wrist = 0.5 * (marks["wrist_radial"] + marks["wrist_ulnar"])
    fore = _unit(wrist - 0.5 * (marks["elbow_lateral"] + marks["elbow_medial"]))
    radial = _unit(marks["wrist_radial"] - marks["wrist_ulnar"])
    hand_dir = _unit(marks["hand"] - wrist)
    R_anat = _hand_frames(fore, radial, hand_dir, deviation=robot.dof == 7)[0]
    R_hand = frames[-1, :3, :3]
    return R_anat.T @ R_hand, R_hand.T @ (frames[-1, :3, 3] - frames[5, :3, 3])


def _unbounded_solver(robot: Robot) -> ClosedFormIK:
    """The robot's solver with a 2π window centred on each joint's range for its limits."""
    mid = robot.q_limits.mean(axis=0)
    return ClosedFormIK(robot.model, np.stack([mid - math.pi, mid + math.pi]))


def _swivel(robot: Robot, centre: NDArray[np.float64], elbow: NDArray[np.float64],
            wrist: NDArray[np.float64], elbow_axis: NDArray[np.float64]) -> NDArray[np.float64]:
    """(n,) swivel angle [rad] of the measured elbow, in the robot's convention."""
    sw = wrist - centre
    n = _unit(sw)
    e_pos = (elbow - centre) - np.sum((elbow - centre) * n, axis=1, keepdims=True) * n
    e_axis = _axis_sign(robot) * np.cross(elbow_axis, n)
    bend = np.arccos(np.clip(np.sum(_unit(elbow - centre) * _unit(wrist - elbow), axis=1),
                             -1.0, 1.0))
    e = np.where((bend > _STRAIGHT_BEND_RAD)[:, None], e_pos, e_axis)
    u, v = circle_basis(ArrayMath, tuple(n.T))
    swivel: NDArray[np.float64] = np.arctan2(np.sum(e * np.stack(v, axis=1), axis=1),
                                             np.sum(e * np.stack(u, axis=1), axis=1))
    return swivel


def _axis_sign(robot: Robot) -> float:
    """+1 or -1: the sign that makes (epicondyle axis x shoulder->wrist) point to the elbow."""
    q = robot.q_from_anatomical(np.radians([20, 40, 10, 60] + [0] * (robot.dof - 4)))
    marks = landmarks_base(robot, q[None])
    frames = robot.frames(q)
    centre, elbow, wrist = frames[1, :3, 3], frames[ELBOW_FRAME, :3, 3], frames[5, :3, 3]
    n = _unit(wrist - centre)
    axis = _unit(marks["elbow_lateral"][0] - marks["elbow_medial"][0])
    e = (elbow - centre) - np.dot(elbow - centre, n) * n
    return 1.0 if np.dot(np.cross(axis, n), e) > 0 else -1.0


def _continuous(q: NDArray[np.float64], valid: NDArray[np.bool_], q_start: NDArray[np.float64]
                ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Branches q (n, B, dof), valid (n, B) -> the path nearest frame to frame (n, dof) and
    whether each frame had a solution (frames without hold the previous one)."""
    out = np.empty((q.shape[0], q.shape[2]))
    reached: NDArray[np.bool_] = np.any(valid, axis=1)
    previous = q_start
    for i in range(len(q)):
        if reached[i]:
            diff = np.abs((q[i] - previous + math.pi) % (2 * math.pi) - math.pi).sum(axis=1)
            diff[~valid[i]] = np.inf
            chosen = q[i, int(np.argmin(diff))]
            # The same angle as the previous frame's, not a whole turn away.
            previous = previous + (chosen - previous + math.pi) % (2 * math.pi) - math.pi
        out[i] = previous
    return out, reached


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    unit: NDArray[np.float64] = v / np.linalg.norm(v, axis=-1, keepdims=True)
    return unit
