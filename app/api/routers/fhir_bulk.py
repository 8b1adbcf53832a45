"""Bulk Data export on ``/fhir`` (Bulk Data Access IG 2.0): kick-off, status, files.

``GET /fhir/$export`` (every type) and ``GET /fhir/Patient/$export`` (the patient compartment)
with ``Prefer: respond-async`` answer 202 with ``Content-Location``, the status URL. Polling it
answers 202 with ``X-Progress`` while the export process runs, then 200 with the manifest;
``DELETE`` cancels or removes a job. The files are served to the caller that started the job,
with read access to their type, until the job expires (then they are deleted). There are no
groups in the console, so ``Group/{id}/$export`` is not offered.
"""

from __future__ import annotations

import multiprocessing
import re
import secrets
import time
from pathlib import Path

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, Response

from app.api.context import in_thread
from app.api.fhir_access import (FHIR_NDJSON, FhirCaller, FhirResponse, FhirRoute, base_url,
                                 grant_of, require, require_some)
from app.api.security import Principal
from app.api.settings import default_data_dir
from app.fhir.bulk import file_name, manifest, remove_expired, run_export
from app.fhir.outcome import FhirError
from app.fhir.scopes import READ
from app.fhir.search import instant_parameter
from app.fhir.service import PATIENT_COMPARTMENT, READABLE
from app.storage import utc_now, write_transaction
from app.storage import fhir_exports as export_store

router = APIRouter(route_class=FhirRoute)
OUTPUT_FORMATS = ("application/fhir+ndjson", "application/ndjson", "ndjson")
ACCEPTED = ("application/fhir+json", "application/json", "*/*")
KICK_OFF_PARAMS = ("_type", "_since", "_outputFormat")
_JOB = re.compile(r"^[0-9a-f]{32}$")
_RESPONSES = {200: {"description": "the manifest (status) or an NDJSON file"},
              202: {"description": "accepted (kick-off: Content-Location) or still running "
                                   "(status: X-Progress)"},
              400: {"description": "OperationOutcome: no Prefer: respond-async, or a bad "
                                   "parameter"},
              401: {"description": "no or unknown credentials"},
              403: {"description": "OperationOutcome: no read access to a requested type"},
              404: {"description": "OperationOutcome: no such job (or it expired)"},
              500: {"description": "OperationOutcome: the export failed"}}


def _root(request: Request) -> Path:
    settings = request.app.state.settings
    if settings.fhir_export_dir:
        return Path(settings.fhir_export_dir)
    if isinstance(settings.db_path, Path):
        return settings.db_path.parent / "fhir-exports"
    return default_data_dir() / "fhir-exports"         # a shared database: this station's files


def _processes(request: Request) -> dict:
    """The export processes this server started, by job id (made on first use)."""
    if getattr(request.app.state, "fhir_export_processes", None) is None:
        request.app.state.fhir_export_processes = {}
    return request.app.state.fhir_export_processes


def _db(request: Request):
    return request.app.state.storage.thread_db()


def _sweep(request: Request) -> None:
    remove_expired(_db(request), _root(request), time.time())


def _types(request: Request, principal: Principal, level: str) -> list[str]:
    allowed = READABLE if level == "system" else PATIENT_COMPARTMENT
    raw = request.query_params.get("_type")
    if raw is None:
        types = grant_of(principal).readable(allowed)
        if not types:
            raise FhirError(403, f"{principal.label} may read none of the exportable types "
                                 f"({', '.join(allowed)}); it needs SMART system/<Type>.rs")
        return types
    types = [t.strip() for t in raw.split(",") if t.strip()]
    for resource_type in types:
        if resource_type not in allowed:
            raise FhirError(400, f"_type: got {resource_type!r}; allowed at this level: "
                                 + ", ".join(allowed), code="not-supported", expression="_type")
        require(principal, resource_type, READ)
    if not types:
        raise FhirError(400, "_type: empty; allowed: a comma-separated list of "
                             + ", ".join(allowed), expression="_type")
    return list(dict.fromkeys(types))


def _since(request: Request) -> str | None:
    raw = request.query_params.get("_since")
    return None if raw is None else instant_parameter(raw, name="_since")


async def _kick_off(request: Request, principal: Principal, level: str) -> Response:
    require_some(principal)
    if "respond-async" not in request.headers.get("prefer", ""):
        raise FhirError(400, "a Bulk Data kick-off needs the header Prefer: respond-async",
                        expression="Prefer")
    accept = request.headers.get("accept", "application/fhir+json")
    if not any(a in accept for a in ACCEPTED):
        raise FhirError(400, f"Accept: got {accept!r}; allowed: application/fhir+json",
                        expression="Accept")
    for name in request.query_params:
        if name not in KICK_OFF_PARAMS:
            raise FhirError(400, f"$export: unsupported parameter {name!r}; allowed: "
                                 + ", ".join(KICK_OFF_PARAMS), code="not-supported",
                            expression=name)
    output_format = request.query_params.get("_outputFormat", OUTPUT_FORMATS[0])
    if output_format not in OUTPUT_FORMATS:
        raise FhirError(400, f"_outputFormat: got {output_format!r}; allowed: "
                             + ", ".join(OUTPUT_FORMATS), expression="_outputFormat")
    types, since = _types(request, principal, level), _since(request)
    job_id = secrets.token_hex(16)
    db = _db(request)
    _sweep(request)
    with write_transaction(db):
        export_store.create_export(db, job_id=job_id, level=level, types=types, since=since,
                                   request_url=str(request.url), base_url=base_url(request),
                                   owner=principal.label, transaction_time=utc_now())
    process = multiprocessing.get_context("spawn").Process(
        target=run_export, name=f"rehab-fhir-export-{job_id[:8]}", daemon=True,
        args=(str(request.app.state.storage.path), job_id, str(_root(request) / job_id),
              request.app.state.settings.fhir_export_expiry_s))
    await in_thread(process.start)
    _processes(request)[job_id] = process
    return Response(status_code=202, headers={
        "Content-Location": f"{base_url(request)}/$export-status/{job_id}"})


@router.get("/$export", summary="Bulk Data: export every resource type (Prefer: "
            "respond-async)", responses=_RESPONSES)
async def export_system(request: Request, principal: FhirCaller):
    return await _kick_off(request, principal, "system")


@router.get("/Patient/$export", summary="Bulk Data: export every patient's compartment "
            "(Prefer: respond-async)", responses=_RESPONSES)
async def export_patients(request: Request, principal: FhirCaller):
    return await _kick_off(request, principal, "patient")


def _job(request: Request, principal: Principal, job_id: str) -> dict:
    """The caller's job (another caller's is 404, as if it did not exist)."""
    require_some(principal)
    _sweep(request)
    job = export_store.get_export(_db(request), job_id) if _JOB.match(job_id) else None
    if job is None or job["owner"] != principal.label:
        raise FhirError(404, f"no export {job_id!r}: unknown, another caller's, or expired "
                             "and deleted")
    return job


def _settle(request: Request, job: dict) -> dict:
    """A job still in progress whose process has ended (killed, crashed) is failed: it will
    never finish, and polling must not wait for it forever."""
    process = _processes(request).get(job["id"])
    if job["status"] != "in-progress" or (process is not None and process.is_alive()):
        return job
    db = _db(request)
    job = export_store.get_export(db, job["id"])          # it may have finished meanwhile
    if job["status"] == "in-progress":
        code = process.exitcode if process is not None else "unknown: not started here"
        with write_transaction(db):
            export_store.update_export(
                db, job["id"], status="failed", finished_unix=time.time(),
                error=f"the export process ended without finishing (exit code {code})",
                expires_unix=time.time() + request.app.state.settings.fhir_export_expiry_s)
        job = export_store.get_export(db, job["id"])
    return job


@router.get("/$export-status/{job_id}", summary="Bulk Data: the status of an export",
            responses=_RESPONSES)
async def export_status(job_id: str, request: Request, principal: FhirCaller):
    job = _settle(request, _job(request, principal, job_id))
    if job["status"] == "in-progress":
        return Response(status_code=202, headers={"X-Progress": job["progress"] or "starting",
                                                  "Retry-After": "1"})
    if job["status"] == "failed":
        raise FhirError(500, f"export {job_id} failed: {job['error']}")
    expires = time.strftime("%a, %d %b %Y %H:%M:%S GMT", time.gmtime(job["expires_unix"]))
    return FhirResponse(manifest(job), headers={"Expires": expires}, media_type="application/json")


@router.delete("/$export-status/{job_id}", summary="Bulk Data: cancel or remove an export",
               responses=_RESPONSES)
async def export_delete(job_id: str, request: Request, principal: FhirCaller):
    job = _job(request, principal, job_id)
    process = _processes(request).pop(job["id"], None)
    if process is not None and process.is_alive():
        process.terminate()
        await in_thread(process.join, 10)
    db = _db(request)
    with write_transaction(db):
        export_store.update_export(db, job["id"], expires_unix=0.0)
    _sweep(request)
    return Response(status_code=202)


@router.get("/bulk-files/{job_id}/{name}", summary="Bulk Data: one NDJSON file of an export",
            responses={**_RESPONSES, 200: {"content": {FHIR_NDJSON: {}},
                                           "description": "NDJSON, a resource a line"}})
async def export_file(job_id: str, name: str, request: Request, principal: FhirCaller):
    job = _job(request, principal, job_id)
    resource_type = name.removesuffix(".ndjson")
    if job["status"] != "completed" or resource_type not in job["types"] \
            or name != file_name(resource_type):
        raise FhirError(404, f"no file {name!r} in export {job_id}; files: " + ", ".join(
            o["url"].rsplit("/", 1)[1] for o in job["output"] or []))
    require(principal, resource_type, READ)
    path = _root(request) / job["id"] / name
    if not path.is_file():
        raise FhirError(404, f"no file {name!r} in export {job_id} (no {resource_type} "
                             "matched)")
    return FileResponse(path, media_type=FHIR_NDJSON)

