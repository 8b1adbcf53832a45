"""``rehab mocap import FILE``: a motion capture (C3D, Qualisys TSV) to a planned exercise."""

from __future__ import annotations

import argparse
from pathlib import Path

from app.api.settings import db_target
from app.cli.command import Result, add_command
from app.cli.arguments import finite_float
from app.kinematics import known_robots, load_robot
from app.mocap.marker_map import ROLES


def register(commands) -> None:
    mocap = commands.add_parser("mocap", help="exercises from motion capture",
                                description="exercises from motion capture")
    sub = mocap.add_subparsers(dest="mocap_command", required=True, metavar="COMMAND")
    parser = add_command(sub, "import", help="import a C3D or Qualisys TSV recording: joint "
                         "angles, keyframes and the planned exercise", run=_import)
    parser.add_argument("file", type=Path, metavar="FILE", help="a .c3d or Qualisys .tsv file")
    parser.add_argument("--robot", required=True, help="robot id (" + ", ".join(known_robots())
                        + ")")
    parser.add_argument("--marker", action="append", default=[], metavar="ROLE=LABEL",
                        required=True, help="which label plays which role (repeat; roles: "
                        + ", ".join(ROLES) + "; the label exactly as in the file)")
    parser.add_argument("--fit-fraction", type=finite_float, default=None, metavar="F",
                        help="fit a motion beyond the ROM into this central part of it "
                        "(reported); without it such a motion is refused")
    parser.add_argument("--patient", type=int, default=None, metavar="PID",
                        help="plan within this patient's current ROM and save the result as "
                        "the patient's custom exercise")
    parser.add_argument("--name", default=None, help="the saved exercise's name (default: the "
                        "file name)")
    parser.add_argument("--db", type=db_target, default=None, metavar="PATH",
                        help="database file (with --patient; default $REHAB_DB)")


def _import(args: argparse.Namespace) -> Result:
    from app.mocap import import_motion
    robot = load_robot(args.robot)
    db = None
    if args.patient is not None:
        from app.cli.server import _storage
        from app.exceptions import InvalidInput
        from app.storage import patients as patient_store
        db = _storage(args).connect()
        patient_store.require_patient(db, args.patient)
        rom_row = patient_store.current_rom(db, args.patient, robot.id)
        if rom_row is None:
            raise InvalidInput("--patient", args.patient, f"a patient with a ROM profile on "
                               f"{robot.id} (PUT /api/v1/patients/{args.patient}/rom first)")
        rom_row = {**rom_row}
    result = import_motion(args.file, robot, args.marker, fit_fraction=args.fit_fraction,
                           rom=None if db is None else _rom_for(robot, rom_row))
    data = result.document()
    if db is not None:
        from app.storage import write_transaction
        from app.storage.custom_exercises import create_custom_exercise
        with write_transaction(db):
            saved = create_custom_exercise(db, patient_id=args.patient,
                                           name=args.name or result.recording.source,
                                           created_by="cli", **_record(result))
        data["saved"] = {"id": saved["id"], "exercise": f"custom-{saved['id']}",
                         "version": saved["version"]}
        db.close()
    plan = data["plan"]
    lines = [f"{result.recording.source}: {result.recording.frames} frames at "
             f"{result.recording.rate_hz:g} Hz, {result.recording.file_format}",
             "segments: " + ", ".join(f"{k} {v:.3f} m" for k, v in data["segments_m"].items()),
             f"glenohumeral centre: {data['glenohumeral_centre']}",
             "gaps filled: " + (", ".join(f"{g['label']} {g['frames_filled']} frames "
                                          f"(longest {g['longest_s']:.2f} s)"
                                          for g in data["gaps"] if g["gaps"]) or "none"),
             f"keyframes: {len(data['exercise']['keyframes'])}; planned "
             f"{plan['duration_s']:.2f} s"]
    lines += [f"  {a}" for a in plan["adjustments"]]
    if "saved" in data:
        lines.append(f"saved as {data['saved']['exercise']} (version {data['saved']['version']})")
    return Result("\n".join(lines), data)


def _rom_for(robot, rom_row):
    """The patient's ROM version (the capture's own segments are fitted after it)."""
    from app.prescribing import rom_profile
    return rom_profile(robot, rom_row)


def _record(result) -> dict:
    record = result.exercise_record("")
    record.pop("name")
    return record
