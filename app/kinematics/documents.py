"""A robot, its forward and its inverse kinematics as the contract's JSON documents: the one
shape of ``rehab robots|fk|ik --json`` and of ``GET /robots``, ``POST /robots/{robot}/fk|ik``
(CONTRACT.md). Degrees at this edge, radians inside."""

from __future__ import annotations

import math

import numpy as np

from app.exceptions import InvalidInput
from app.kinematics.robot import Robot
from app.kinematics.rotations import pose_from_position_xyz_fixed, xyz_fixed_from_matrix


def robot_document(robot: Robot) -> dict:
    """The model: device limits (anatomical and joint coordinates, deg) and segment lengths."""
    q_min, q_max = np.degrees(robot.q_limits)
    joints = [{"id": j.id, "min_deg": j.min_deg, "max_deg": j.max_deg,
               "anatomical_offset_deg": j.anatomical_offset_deg,
               "anatomical_sign": j.anatomical_sign, "limits_source": j.limits_source,
               "q_min_deg": float(lo), "q_max_deg": float(hi)}
              for j, lo, hi in zip(robot.model.joints, q_min, q_max)]
    twist = robot.model.humerus_twist
    return {"id": robot.id, "name": robot.model.name, "dof": robot.dof, "side": robot.model.side,
            "segments_m": dict(robot.model.segments_m), "joints": joints,
            "humerus_twist": {"min_deg": twist.min_deg, "max_deg": twist.max_deg,
                              "limits_source": twist.limits_source}}


def fk_document(robot: Robot, q_deg, *, field: str = "q_deg") -> dict:
    """The hand pose of joint angles ``q_deg`` (dof,) [deg]; ``field``: the input's name in
    an error (``--q-deg`` on the command line)."""
    if len(q_deg) != robot.dof:
        raise InvalidInput(field, f"{len(q_deg)} angles", f"exactly {robot.dof} angles for "
                                                          f"{robot.id}")
    q = np.radians(np.asarray(q_deg, dtype=float))
    T = robot.fk(q)
    outside = [name for name, ok in zip(robot.joint_names, robot.joints_within_limits(q))
               if not ok]
    return {"robot": robot.id, "q_deg": [float(v) for v in q_deg], "T": T.tolist(),
            "position_m": T[:3, 3].tolist(),
            "xyz_fixed_rad": xyz_fixed_from_matrix(T[:3, :3]).tolist(),
            "anatomical_deg": np.degrees(robot.anatomical_from_q(q)).tolist(),
            "outside_device_limits": outside}


def ik_document(robot: Robot, position_m, xyz_fixed_rad, swivel_deg: float | None) -> dict:
    """Every joint solution within the device limits for a hand pose (exo7: at the swivel)."""
    T = pose_from_position_xyz_fixed(position_m, xyz_fixed_rad)
    solutions = robot.ik(T, swivel=None if swivel_deg is None else math.radians(swivel_deg))
    return {"robot": robot.id, "solutions": [
        {"q_deg": np.degrees(q).tolist(),
         "anatomical_deg": np.degrees(robot.anatomical_from_q(q)).tolist(),
         "swivel_deg": math.degrees(robot.swivel(q))} for q in solutions]}
