"""``rehab plan`` and ``rehab exercises``: trajectories within the patient's ROM."""

from __future__ import annotations

import argparse
import json

import numpy as np

from app.cli.command import Result, add_command
from app.cli.arguments import (add_segment_options, finite_float, positive_float, positive_int,
                               segments_from)
from app.exceptions import InvalidInput
from app.kinematics import known_robots, load_robot
from app.trajectory import (DEFAULT_MAX_ACCELERATION_DEG_S2, DEFAULT_MAX_VELOCITY_DEG_S,
                            RomProfile, exercise_catalogue, plan_exercise)
from app.trajectory.export import trajectory_csv, trajectory_document

DEFAULT_RATE_HZ = 100.0


def register(commands) -> None:
    plan = add_command(commands, "plan", help="plan an exercise within the patient's ROM; the "
                       "trajectory is checked at 1 kHz before it is printed", run=_plan)
    plan.add_argument("--rate-hz", type=positive_float, default=DEFAULT_RATE_HZ, metavar="R",
                      help=f"output sampling rate [Hz] (default {DEFAULT_RATE_HZ:g}; the "
                      "validation always samples at 1 kHz)")
    plan.add_argument("--format", choices=("json", "csv"), default=None,
                      help="print the samples as JSON (same as --json) or CSV")
    add_plan_options(plan)

    exercises = add_command(commands, "exercises", help="list the exercise templates and their "
                            "parameters", run=_exercises)
    exercises.add_argument("--robot", default=None,
                           help="only those available on this robot")


def add_plan_options(parser: argparse.ArgumentParser, *, stored: bool = False) -> None:
    """The exercise, robot, template parameters and patient ROM options (plan, simulate).
    ``stored``: a stored prescription may stand for them (the exercise and robot optional)."""
    parser.add_argument("exercise", nargs="?" if stored else None,
                        help="exercise id (see `rehab exercises`)")
    parser.add_argument("--robot", required=not stored, help="robot id (" +
                        ", ".join(known_robots()) + ")")
    template = parser.add_argument_group("template parameters (default: the template's)")
    template.add_argument("--duration-s", type=positive_float, metavar="S",
                          help="moving time of one repetition [s]")
    template.add_argument("--repetitions", type=positive_int, metavar="N")
    template.add_argument("--hold-s", type=finite_float, metavar="S",
                          help="dwell at each dwell keyframe [s]")
    template.add_argument("--fraction", type=finite_float, metavar="F",
                          help="single-joint exercises: part of the range moved through")
    rom = parser.add_argument_group("patient ROM and planning")
    rom.add_argument("--rom", nargs=3, action="append", default=[],
                     metavar=("JOINT", "MIN", "MAX"),
                     help="the patient's range of a joint [anatomical deg] (repeatable; "
                     "other joints keep the device limits); JOINT humerus_twist narrows the "
                     "twist range (internal positive, default -90 70)")
    rom.add_argument("--max-velocity-deg-s", type=finite_float,
                     default=DEFAULT_MAX_VELOCITY_DEG_S, metavar="V",
                     help=f"velocity cap, every joint (default {DEFAULT_MAX_VELOCITY_DEG_S:g})")
    rom.add_argument("--max-acceleration-deg-s2", type=finite_float,
                     default=DEFAULT_MAX_ACCELERATION_DEG_S2, metavar="A",
                     help="acceleration cap, every joint (default "
                     f"{DEFAULT_MAX_ACCELERATION_DEG_S2:g})")
    rom.add_argument("--fit-fraction", type=finite_float, metavar="F",
                     help="fit the keyframes into this central part of the patient's range "
                     "(e.g. 0.9); reported")
    rom.add_argument("--warm-up-cycles", type=int, default=0, metavar="N",
                     help="warm-up cycles before the repetitions, short of the full range")
    rom.add_argument("--warm-up-start-deg", type=finite_float, default=10.0, metavar="D",
                     help="how far short the first warm-up cycle stops [deg] (default 10)")
    rom.add_argument("--start-q-deg", type=finite_float, nargs="+", metavar="Q",
                     help="measured pose to start from, q1..qn [deg] (robot joint coordinates)")
    add_segment_options(parser)


def plan_from_args(args: argparse.Namespace):
    """(robot, rom, plan) from the options of :func:`add_plan_options`."""
    robot = load_robot(args.robot, **segments_from(args))
    joints = _rom_table(args.rom)
    rom = RomProfile.for_robot(robot, joints, humerus_twist_deg=joints.pop("humerus_twist", None),
                               max_velocity_deg_s=args.max_velocity_deg_s,
                               max_acceleration_deg_s2=args.max_acceleration_deg_s2)
    start_q = None
    if args.start_q_deg is not None:
        if len(args.start_q_deg) != robot.dof:
            raise InvalidInput("--start-q-deg", f"{len(args.start_q_deg)} angles",
                               f"exactly {robot.dof} angles for {robot.id}")
        start_q = np.radians(args.start_q_deg)
    plan = plan_exercise(robot, args.exercise, rom=rom, duration_s=args.duration_s,
                         repetitions=args.repetitions, hold_s=args.hold_s,
                         fraction=args.fraction, fit_fraction=args.fit_fraction,
                         warm_up_cycles=args.warm_up_cycles,
                         warm_up_start_deg=args.warm_up_start_deg, start_q=start_q)
    return robot, rom, plan


def _plan(args: argparse.Namespace) -> Result:
    _, _, plan = plan_from_args(args)
    document = trajectory_document(plan, args.rate_hz)
    if args.format == "csv":
        return Result(trajectory_csv(plan, args.rate_hz), document)
    if args.format == "json":
        return Result(json.dumps(document), document)
    return Result(_summary(plan, document), document)


def _rom_table(rows: list[list[str]]) -> dict[str, tuple[float, float]]:
    table = {}
    for joint, lo, hi in rows:
        try:
            bounds = (finite_float(lo), finite_float(hi))
        except argparse.ArgumentTypeError as exc:
            raise InvalidInput(f"--rom {joint}", [lo, hi], f"two finite numbers of degrees "
                               f"({exc})") from None
        if joint in table:
            raise InvalidInput("--rom", joint, "each joint at most once")
        table[joint] = bounds
    return table


def _summary(plan, document: dict) -> str:
    v = document["validation"]
    lines = [f"{plan.exercise} on {plan.robot_id}: {plan.duration_s:.2f} s "
             f"(asked {plan.nominal_duration_s:.2f} s), {len(document['t_s'])} samples at "
             f"{document['rate_hz']:g} Hz; checked at {v['rate_hz']:g} Hz "
             f"({v['samples']} samples): inside the ROM limits and the caps",
             "  parameters: " + ", ".join(f"{k}={val:g}" for k, val in plan.parameters.items()),
             f"  {'keyframe':<12} {'cycle':>5} {'t [s]':>8}  anatomical [deg] "
             f"({', '.join(document['joints'])})"]
    for k in document["keyframes"]:
        lines.append(f"  {k['name']:<12} {k['cycle']:>5} {k['t_s']:8.3f}  "
                     + " ".join(f"{a:7.2f}" for a in k["anatomical_deg"])
                     + ("" if k["source"] in ("posture", "band") else f"  ({k['source']})"))
    lines.append(f"  {'joint':<20} {'min':>8} {'max':>8} {'|qd| max':>10} {'|qdd| max':>10}"
                 "   (deg, deg/s, deg/s²)")
    for j, name in enumerate(document["joints"]):
        lines.append(f"  {name:<20} {v['anatomical_min_deg'][j]:8.2f} "
                     f"{v['anatomical_max_deg'][j]:8.2f} {v['peak_velocity_deg_s'][j]:10.3f} "
                     f"{v['peak_acceleration_deg_s2'][j]:10.3f}")
    lines += [f"  adjusted: {a}" for a in plan.adjustments] or ["  adjusted: nothing"]
    return "\n".join(lines)


def _exercises(args: argparse.Namespace) -> Result:
    rows = exercise_catalogue(None if args.robot is None else load_robot(args.robot))
    lines = []
    for row in rows:
        lines.append(f"{row['id']:<20} {row['name']} ({', '.join(row['robots'])})")
        lines.append(f"  {row['description']}")
        lines.append("  " + ", ".join(f"{p['name']}={p['default']:g}"
                                      + (f" {p['unit']}" if p["unit"] else "")
                                      for p in row["parameters"]))
    return Result("\n".join(lines), {"exercises": rows})
