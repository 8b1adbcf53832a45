"""``rehab robots``, ``rehab fk`` and ``rehab ik``."""

from __future__ import annotations

import argparse
import math

import numpy as np

from app.cli.command import Result, add_command
from app.cli.arguments import add_segment_options, finite_float, segments_from
from app.exceptions import InvalidInput
from app.kinematics import (known_robots, load_robot, pose_from_position_xyz_fixed,
                            xyz_fixed_from_matrix)


def register(commands) -> None:
    add_command(commands, "robots", help="list the robot models and their device limits",
                run=_robots)

    fk = add_command(commands, "fk", help="forward kinematics: hand pose from joint angles",
                     run=_fk)
    fk.add_argument("robot", help="robot id (" + ", ".join(known_robots()) + ")")
    fk.add_argument("--q-deg", type=finite_float, nargs="+", required=True, metavar="Q",
                    help="joint angles q1..qn [deg], robot joint coordinates")
    add_segment_options(fk)

    ik = add_command(commands, "ik", help="closed-form inverse kinematics: every joint solution "
                                          "within the device limits", run=_ik)
    ik.add_argument("robot", help="robot id (" + ", ".join(known_robots()) + ")")
    ik.add_argument("--position-m", type=finite_float, nargs=3, required=True,
                    metavar=("X", "Y", "Z"), help="hand position in the base frame [m]")
    ik.add_argument("--xyz-fixed-rad", type=finite_float, nargs=3, required=True,
                    metavar=("A", "B", "G"), help="hand orientation, X-Y-Z fixed angles [rad]")
    ik.add_argument("--swivel-deg", type=finite_float, default=None, metavar="S",
                    help="exo7: elbow swivel angle [deg] (0 = elbow lowest)")
    add_segment_options(ik)


def _robots(args: argparse.Namespace) -> Result:
    robots = []
    lines = []
    for robot_id in known_robots():
        robot = load_robot(robot_id)
        joints = [{"id": j.id, "min_deg": j.min_deg, "max_deg": j.max_deg,
                   "anatomical_offset_deg": j.anatomical_offset_deg,
                   "anatomical_sign": j.anatomical_sign, "limits_source": j.limits_source}
                  for j in robot.model.joints]
        robots.append({"id": robot_id, "name": robot.model.name, "dof": robot.dof,
                       "side": robot.model.side, "segments_m": robot.model.segments_m,
                       "joints": joints})
        lines.append(f"{robot_id}: {robot.model.name} ({robot.dof} DOF, {robot.model.side} arm)")
        lines.append(f"  {'joint':<20} {'min':>7} {'max':>7}  (anatomical deg)")
        lines += [f"  {j['id']:<20} {j['min_deg']:7.1f} {j['max_deg']:7.1f}" for j in joints]
        lines.append("  segments: " + ", ".join(f"{k} {v:.3f} m"
                                                for k, v in robot.model.segments_m.items()))
    return Result("\n".join(lines), {"robots": robots})


def _fk(args: argparse.Namespace) -> Result:
    robot = load_robot(args.robot, **segments_from(args))
    if len(args.q_deg) != robot.dof:
        raise InvalidInput("--q-deg", f"{len(args.q_deg)} angles",
                           f"exactly {robot.dof} angles for {robot.id}")
    q = np.radians(args.q_deg)
    T = robot.fk(q)
    angles = xyz_fixed_from_matrix(T[:3, :3])
    anatomical = np.degrees(robot.anatomical_from_q(q))
    outside = [name for name, ok in zip(robot.joint_names, _joint_ok(robot, q)) if not ok]
    data = {"robot": robot.id, "q_deg": list(args.q_deg), "T": T.tolist(),
            "position_m": T[:3, 3].tolist(), "xyz_fixed_rad": angles.tolist(),
            "anatomical_deg": anatomical.tolist(), "outside_device_limits": outside}
    lines = [f"{robot.id} hand pose",
             "  position [m]      " + "  ".join(f"{v:+.6f}" for v in T[:3, 3]),
             "  xyz fixed [rad]   " + "  ".join(f"{v:+.6f}" for v in angles),
             "  T_base_hand",
             *("    " + "  ".join(f"{v:+.6f}" for v in row) for row in T),
             f"  {'joint':<20} {'q [deg]':>9} {'anatomical [deg]':>17}",
             *(f"  {n:<20} {qd:9.3f} {ad:17.3f}" for n, qd, ad in
               zip(robot.joint_names, args.q_deg, anatomical))]
    if outside:
        lines.append("  outside the device limits: " + ", ".join(outside))
    return Result("\n".join(lines), data)


def _ik(args: argparse.Namespace) -> Result:
    robot = load_robot(args.robot, **segments_from(args))
    T = pose_from_position_xyz_fixed(args.position_m, args.xyz_fixed_rad)
    swivel = None if args.swivel_deg is None else math.radians(args.swivel_deg)
    solutions = robot.ik(T, swivel=swivel)
    rows = [{"q_deg": np.degrees(q).tolist(),
             "anatomical_deg": np.degrees(robot.anatomical_from_q(q)).tolist(),
             "swivel_deg": math.degrees(robot.swivel(q))} for q in solutions]
    lines = [f"{robot.id}: {len(rows)} solution(s) within the device limits"]
    if rows:
        lines.append("  # " + " ".join(f"{n[:10]:>10}" for n in robot.joint_names) + "   (q deg)")
        lines += [f"  {k} " + " ".join(f"{v:10.4f}" for v in row["q_deg"])
                  for k, row in enumerate(rows, 1)]
    return Result("\n".join(lines), {"robot": robot.id, "solutions": rows})


def _joint_ok(robot, q) -> np.ndarray:
    return (q >= robot.q_limits[0] - 1e-9) & (q <= robot.q_limits[1] + 1e-9)
