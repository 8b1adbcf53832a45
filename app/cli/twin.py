"""``rehab twin``: write the twin's MJCF, to open in MuJoCo's own viewer."""

from __future__ import annotations

import argparse
from pathlib import Path

import mujoco

from app.cli.command import Result, add_command
from app.cli.arguments import add_segment_options, positive_float, segments_from
from app.exceptions import InvalidInput
from app.kinematics import known_robots, load_robot
from app.twin import (DEFAULT_BODY_MASS_KG, PATIENT_MODELS, TABLE_SOURCE, segment_inertias,
                      write_twin_mjcf)


def register(commands) -> None:
    twin = add_command(commands, "twin", help="write the MuJoCo digital twin (MJCF) of a robot "
                                              "with a patient's arm", run=_twin)
    twin.add_argument("robot", help="robot id (" + ", ".join(known_robots()) + ")")
    twin.add_argument("--out", required=True, metavar="FILE.xml", help="MJCF file to write")
    twin.add_argument("--body-mass-kg", type=positive_float, default=DEFAULT_BODY_MASS_KG,
                      metavar="M", help=f"patient body mass [kg] (default {DEFAULT_BODY_MASS_KG:g})")
    twin.add_argument("--patient-model", choices=PATIENT_MODELS, default="relaxed",
                      help="the patient's own joint torques (default relaxed)")
    add_segment_options(twin)


def _twin(args: argparse.Namespace) -> Result:
    robot = load_robot(args.robot, **segments_from(args))
    out = Path(args.out)
    if not out.parent.is_dir():
        raise InvalidInput("--out", str(out), "a file in an existing directory")
    write_twin_mjcf(out, robot, patient=args.patient_model, body_mass_kg=args.body_mass_kg)
    model = mujoco.MjModel.from_xml_path(str(out))     # what the viewer will do with it
    segments = segment_inertias(args.body_mass_kg, robot.model.segments_m)
    data = {"path": str(out), "robot": robot.id, "patient_model": args.patient_model,
            "body_mass_kg": args.body_mass_kg, "segments_m": robot.model.segments_m,
            "segment_masses_kg": {k: s.mass_kg for k, s in segments.items()},
            "anthropometric_table": TABLE_SOURCE, "bodies": model.nbody - 1,
            "joints": model.njnt, "actuators": model.nu, "timestep_s": model.opt.timestep,
            "viewer": f"python -m mujoco.viewer --mjcf {out}"}
    lines = [f"wrote {out}: {robot.id} twin with a {args.patient_model} arm "
             f"({args.body_mass_kg:g} kg body mass)",
             f"  {data['bodies']} bodies, {model.njnt} joints, {model.nu} actuators, "
             f"timestep {model.opt.timestep:g} s",
             *(f"  {k:<10} {robot.model.segments_m[k]:.3f} m  {s.mass_kg:.3f} kg"
               for k, s in segments.items()),
             f"  open it: {data['viewer']}"]
    return Result("\n".join(lines), data)
