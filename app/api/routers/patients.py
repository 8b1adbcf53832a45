"""``/patients``: create, search, read, update; and a patient's session history."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, Query, Request

from app.api.context import Db, audit
from app.api.responses import JsonBytes, json_response, request_data_version
from app.api.schemas.common import PathId, Text
from app.api.schemas.patients import (PatientCreate, PatientList, PatientOut, PatientUpdate,
                                      SessionHistory)
from app.api.security import ClinicianWriter, Reader
from app.exceptions import InvalidInput
from app.storage import write_transaction
from app.storage import patients as store
from app.storage.sessions import list_sessions

router = APIRouter(prefix="/patients", tags=["patients"])
PatientId = PathId("patient")


def _stored(fields: dict) -> dict:
    if fields.get("birth_date") is not None:
        fields["birth_date"] = fields["birth_date"].isoformat()
    return fields


@router.post("", status_code=201, response_model=PatientOut, summary="Register a patient")
async def create_patient(body: PatientCreate, request: Request, db: Db,
                         principal: ClinicianWriter):
    with write_transaction(db):
        patient = store.create_patient(db, _stored(body.model_dump()))
        audit(request, db, principal, "patient.create", patient_id=patient["id"], after=patient)
    request.app.state.patient_lists.invalidate()
    return _with_etag(patient, 201)


@router.get("", response_model=PatientList, summary="List or search patients")
async def list_patients(request: Request, db: Db, principal: Reader,
                        q: Annotated[Text(200) | None, Query(
                            description="part of the name or MRN (case-insensitive)")] = None,
                        limit: Annotated[int, Query(ge=1, le=1000)] = 100,
                        offset: Annotated[int, Query(ge=0, le=10 ** 9)] = 0):
    cache, version = request.app.state.patient_lists, request_data_version(request, db)
    body = cache.get(db, (q, limit, offset), version=version)
    if body is None:
        rows, total = store.list_patients(db, search=q, limit=limit, offset=offset)
        body = json_response({"patients": rows, "total": total, "limit": limit,
                              "offset": offset}).body
        cache.put(db, (q, limit, offset), body, version=version)
    return JsonBytes(body)


def _with_etag(patient: dict, status_code: int = 200):
    response = json_response(patient, status_code)
    response.headers["ETag"] = store.etag(patient["revision"])
    return response


@router.get("/{pid}", response_model=PatientOut, summary="Read a patient (ETag: its revision)")
async def get_patient(pid: PatientId, db: Db, principal: Reader):
    return _with_etag(store.require_patient(db, pid))


@router.patch("/{pid}", response_model=PatientOut,
              summary="Change a patient's record; with If-Match (the ETag read), only if no "
                      "one changed it since (else 409); without, the change applies as sent",
              responses={409: {"description": "If-Match names a stale revision: read again"}})
async def update_patient(pid: PatientId, body: PatientUpdate, request: Request, db: Db,
                         principal: ClinicianWriter,
                         if_match: Annotated[str | None, Header(max_length=100)] = None):
    fields = _stored(body.model_dump(exclude_unset=True))
    for required in ("mrn", "name", "side"):
        if required in fields and fields[required] is None:
            raise InvalidInput(required, None, f"a value: {required} cannot be cleared")
    revision = store.revision_of(if_match) if if_match is not None else None
    with write_transaction(db):
        before = store.require_patient(db, pid)
        after = store.update_patient(db, pid, fields, if_revision=revision)
        audit(request, db, principal, "patient.update", patient_id=pid, before=before,
              after=after)
    request.app.state.patient_lists.invalidate()
    return _with_etag(after)


@router.get("/{pid}/sessions", response_model=SessionHistory,
            summary="The patient's sessions, newest first")
async def patient_sessions(pid: PatientId, db: Db, principal: Reader):
    store.require_patient(db, pid)
    sessions = list_sessions(db, patient_id=pid)
    for session in sessions:
        session.pop("dry_run", None)
    return json_response({"sessions": sessions})
