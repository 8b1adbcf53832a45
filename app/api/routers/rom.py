"""``/patients/{pid}/rom``: the patient's ROM profile per robot, versioned, never overwritten."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query, Request

from app.api.context import Db, audit
from app.api.responses import json_response
from app.api.schemas.common import PathId, Text
from app.api.schemas.rom import RomHistory, RomIn, RomOut
from app.api.security import ClinicianWriter, Reader
from app.prescribing import rom_document, rom_profile
from app.prescribing.robots import robot_by_id
from app.storage import NotFound, write_transaction
from app.storage import patients as store

router = APIRouter(prefix="/patients/{pid}/rom", tags=["rom"])
PatientId = PathId("patient")
RobotQuery = Annotated[Text(40) | None, Query(description="robot id (default: the ROM saved "
                                                           "last, on any robot)")]
KindQuery = Annotated[Literal["passive", "active"], Query(description=(
    "passive (the default: the range that bounds motion) or active (the patient's own)"))]
KindFilter = Annotated[Literal["passive", "active"] | None, Query(description="only versions "
                                                                  "of this kind (default both)")]


@router.put("", response_model=RomOut, summary="Save a new version of the patient's ROM")
async def put_rom(pid: PatientId, body: RomIn, request: Request, db: Db,
                  principal: ClinicianWriter):
    robot = robot_by_id(body.robot)
    given = {joint: r.model_dump() for joint, r in body.joints.items()}
    row = {"robot": robot.id, "kind": body.kind, "joints": given, "max_velocity_deg_s": body.max_velocity_deg_s,
           "max_acceleration_deg_s2": body.max_acceleration_deg_s2,
           "humerus_twist": None if body.humerus_twist is None else
           body.humerus_twist.model_dump()}
    rom_profile(robot, row)                      # within the device limits, min <= max
    with write_transaction(db):
        before = store.current_rom(db, pid, robot.id, body.kind)
        saved = store.add_rom_version(db, pid, created_by=principal.label, **row)
        audit(request, db, principal, "rom.save", patient_id=pid, before=before, after=saved)
    return json_response(rom_document(saved))


@router.get("", response_model=RomOut, summary="The patient's current ROM of a kind (passive: "
            "the one that bounds motion)")
async def get_rom(pid: PatientId, db: Db, principal: Reader, robot: RobotQuery = None,
                  kind: KindQuery = "passive"):
    store.require_patient(db, pid)
    current = store.current_rom(db, pid, robot, kind)
    if current is None:
        raise NotFound(f"{kind} ROM profile", f"patient {pid}"
                       + (f" on {robot}" if robot else ""))
    return json_response(rom_document(current))


@router.get("/history", response_model=RomHistory, summary="Every version, newest first")
async def rom_history(pid: PatientId, db: Db, principal: Reader, robot: RobotQuery = None,
                      kind: KindFilter = None):
    store.require_patient(db, pid)
    return json_response({"versions": [rom_document(r) for r in store.rom_history(
        db, pid, robot, kind)]})
