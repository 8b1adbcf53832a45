"""``rehab robots``, ``rehab fk`` and ``rehab ik``."""

from __future__ import annotations

import argparse

import numpy as np

from app.cli.arguments import add_segment_options, finite_float, segments_from
from app.cli.command import Result, add_command
from app.kinematics import known_robots, load_robot
from app.kinematics.documents import fk_document, ik_document, robot_document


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
    robots, lines = [], []
    for robot_id in known_robots():
        robot = load_robot(robot_id)
        document = robot_document(robot)
        robots.append(document)
        lines.append(f"{robot_id}: {robot.model.name} ({robot.dof} DOF, {robot.model.side} arm)")
        lines.append(f"  {'joint':<20} {'min':>7} {'max':>7}  (anatomical deg)")
        lines += [f"  {j['id']:<20} {j['min_deg']:7.1f} {j['max_deg']:7.1f}"
                  for j in document["joints"]]
        lines.append("  segments: " + ", ".join(f"{k} {v:.3f} m"
                                                for k, v in robot.model.segments_m.items()))
    return Result("\n".join(lines), {"robots": robots})


def _fk(args: argparse.Namespace) -> Result:
    robot = load_robot(args.robot, **segments_from(args))
    data = fk_document(robot, args.q_deg, field="--q-deg")
    T = np.asarray(data["T"])
    lines = [f"{robot.id} hand pose",
             "  position [m]      " + "  ".join(f"{v:+.6f}" for v in data["position_m"]),
             "  xyz fixed [rad]   " + "  ".join(f"{v:+.6f}" for v in data["xyz_fixed_rad"]),
             "  T_base_hand",
             *("    " + "  ".join(f"{v:+.6f}" for v in row) for row in T),
             f"  {'joint':<20} {'q [deg]':>9} {'anatomical [deg]':>17}",
             *(f"  {n:<20} {qd:9.3f} {ad:17.3f}" for n, qd, ad in
               zip(robot.joint_names, args.q_deg, data["anatomical_deg"]))]
    if data["outside_device_limits"]:
        lines.append("  outside the device limits: " + ", ".join(data["outside_device_limits"]))
    return Result("\n".join(lines), data)


def _ik(args: argparse.Namespace) -> Result:
    robot = load_robot(args.robot, **segments_from(args))
    data = ik_document(robot, args.position_m, args.xyz_fixed_rad, args.swivel_deg)
    rows = data["solutions"]
    lines = [f"{robot.id}: {len(rows)} solution(s) within the device limits"]
    if rows:
        lines.append("  # " + " ".join(f"{n[:10]:>10}" for n in robot.joint_names) + "   (q deg)")
        lines += [f"  {k} " + " ".join(f"{v:10.4f}" for v in row["q_deg"])
                  for k, row in enumerate(rows, 1)]
    return Result("\n".join(lines), data)
