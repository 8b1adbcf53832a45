"""Prescriptions: planned within the patient's current ROM, stored exactly, re-made on read."""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Annotated

from fastapi import APIRouter, Query, Request

from app.api.context import Db, audit, in_thread
from app.api.responses import JsonBytes, json_response
from app.api.schemas.common import PathId
from app.api.schemas.prescriptions import (PrescriptionCreate, PrescriptionList, PrescriptionOut,
                                           TrajectoryOut)
from app.api.security import ClinicianWriter, Reader
from app.control.braking import BackOff
from app.exceptions import InvalidInput
from app.interaction import ModeSettings
from app.prescribing import plan_record, trajectory_json
from app.prescribing.exercise_names import exercise_name
from app.prescribing.robots import check_side, robot_by_id
from app.mocap.custom_exercise import template_from_record
from app.storage import custom_exercises as custom_store
from app.storage import write_transaction
from app.storage.custom_exercises import custom_exercise_id
from app.storage import patients as patient_store
from app.storage import prescriptions as store

router = APIRouter(tags=["prescriptions"])
PatientId = PathId("patient")
PrescriptionId = PathId("prescription")


def prescription_document(db, record: dict) -> dict:
    """The stored prescription as the API shows it (the plan's coefficients stay inside)."""
    plan, parameters = record["plan"], record["parameters"]
    return {"id": record["id"], "patient_id": record["patient_id"], "robot": record["robot"],
            "exercise": record["exercise"],
            "exercise_name": exercise_name(db, record["exercise"]), "repetitions": parameters["repetitions"],
            "duration_s": parameters["duration_s"], "parameters": parameters,
            "planned_duration_s": plan["duration_s"],
            "rom_profile_id": record["rom_profile_id"], "rom_version": record["rom"]["version"],
            "rom": record["rom"], "segments_m": record["segments_m"],
            "keyframes": [{"name": k["name"], "cycle": k["cycle"], "t_s": k["t_s"],
                           "q_deg": [math.degrees(v) for v in k["q_rad"]], "source": k["source"]}
                          for k in plan["keyframes"]],
            "adjustments": plan["adjustments"], "notes": record["notes"],
            "interaction": ModeSettings.from_dict(record.get("interaction")).to_dict(),
            "back_off": record.get("back_off"),
            "created_by": record["created_by"], "created_at": record["created_at"]}


@router.post("/patients/{pid}/prescriptions", status_code=201, response_model=PrescriptionOut,
             summary="Prescribe an exercise: planned within the patient's current ROM",
             responses={422: {"description": "bad input, a robot built for the patient's other "
                                             "arm (names side), or the planned motion leaves "
                                             "the ROM or the device limits (names joint, time, "
                                             "angle)"}})
async def create_prescription(pid: PatientId, body: PrescriptionCreate, request: Request,
                              db: Db, principal: ClinicianWriter):
    patient = patient_store.require_patient(db, pid)
    robot = robot_by_id(body.robot)
    check_side(robot, patient)
    rom_row = patient_store.current_rom(db, pid, robot.id)
    if rom_row is None:
        raise InvalidInput("robot", robot.id, f"a robot on which patient {pid} has a ROM profile; "
                           f"PUT /api/v1/patients/{pid}/rom first")
    exercise, template = body.exercise, None
    custom_id = custom_exercise_id(body.exercise)
    if custom_id is not None:                # a patient's custom exercise, by its id
        custom = custom_store.get_custom_exercise(db, custom_id)
        if custom is None or custom["patient_id"] != pid or custom["robot"] != robot.id:
            raise InvalidInput("exercise", body.exercise, f"a custom exercise of patient {pid} "
                               f"on {robot.id} (GET /api/v1/patients/{pid}/exercises)")
        template = template_from_record(custom)
        exercise = template.id
    interaction = _interaction(body)
    back_off = None if body.back_off is None else \
        asdict(BackOff(body.back_off.distance_deg, body.back_off.speed_fraction))
    record = await in_thread(plan_record, robot_id=robot.id, exercise=exercise,
                             segments_m=patient_store.segments_m(patient), rom_row=rom_row,
                             options=body.model_dump(), template=template)
    record["rom"].update(version=rom_row["version"], id=rom_row["id"])
    with write_transaction(db):
        saved = store.create_prescription(db, patient_id=pid, rom_profile_id=rom_row["id"],
                                          notes=body.notes, created_by=principal.label,
                                          interaction=interaction, back_off=back_off,
                                          **record)
        document = prescription_document(db, saved)
        audit(request, db, principal, "prescription.create", patient_id=pid, after=document)
    return json_response(document, 201)


def _interaction(body: PrescriptionCreate) -> dict | None:
    """The mode's settings, validated (InvalidInput names ``interaction.<field>``); None for
    passive with no parameters."""
    if body.interaction is None:
        return None
    given = body.interaction.model_dump(exclude_none=True)
    try:
        return ModeSettings.from_dict(given).to_dict()
    except InvalidInput as exc:
        field = exc.field if exc.field.startswith("interaction.") else f"interaction.{exc.field}"
        raise InvalidInput(field, exc.value, exc.allowed) from None


@router.get("/patients/{pid}/prescriptions", response_model=PrescriptionList,
            summary="The patient's prescriptions, newest first")
async def list_prescriptions(pid: PatientId, db: Db, principal: Reader):
    patient_store.require_patient(db, pid)
    rows = store.list_prescriptions(db, patient_id=pid)
    return json_response({"prescriptions": [
        {**row, "exercise_name": exercise_name(db, row["exercise"])} for row in rows]})


@router.get("/prescriptions/{prescription_id}", response_model=PrescriptionOut,
            summary="Read a prescription")
async def get_prescription(prescription_id: PrescriptionId, db: Db, principal: Reader):
    return json_response(prescription_document(db, store.require_prescription(db,
                                                                              prescription_id)))


@router.get("/prescriptions/{prescription_id}/trajectory", response_model=TrajectoryOut,
            summary="The prescribed trajectory, re-made exactly (as `rehab plan --json`)")
async def get_trajectory(prescription_id: PrescriptionId, db: Db, principal: Reader,
                         rate_hz: Annotated[float, Query(gt=0, le=1000, allow_inf_nan=False,
                                                         description="sampling rate [Hz]")]
                         = 100.0):
    record = store.require_prescription(db, prescription_id)
    return JsonBytes(await in_thread(trajectory_json, record, rate_hz))
