"""Session reports and exports, and the push of a session to a hospital FHIR server.

``GET /sessions/{sid}/report.pdf`` (the stored PDF; one not drawn yet is drawn by the report
workers, ahead of their queue, while the event loop serves others: :func:`report_pdf_of`),
``GET /sessions/{sid}/metrics`` (JSON, or CSV with ``?format=csv`` / ``Accept: text/csv``),
``POST /sessions/{sid}/fhir-push`` (a transaction Bundle to ``settings.fhir_push_url``, with
retries; answers the stored record) and ``GET /sessions/{sid}/fhir-pushes``.
"""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import Response

from app.api.context import Db, audit, in_thread
from app.api.responses import json_response
from app.api.schemas.common import PathId
from app.api.security import ClinicianWriter, Reader
from app.exceptions import InvalidInput
from app.fhir.push import push_session
from app.reports.exports import metrics_csv
from app.reports.record import load_record, outcomes
from app.reports.renderer import ReportUnavailable
from app.reports.service import stored_session_report
from app.storage import reports as report_store
from app.storage import sessions as session_store
from app.storage import write_transaction

router = APIRouter(tags=["reports"])
SessionId = PathId("session")


@router.get("/sessions/{sid}/report.pdf", summary="The session report (PDF)",
            responses={200: {"content": {"application/pdf": {}}, "description": "the PDF"}})
async def report_pdf(sid: SessionId, request: Request, db: Db, principal: Reader):
    session_store.require_session(db, sid)
    try:
        pdf = await report_pdf_of(request, sid)
    except ReportUnavailable as exc:
        raise HTTPException(503, f"{exc}; try again later", headers={"Retry-After": "5"}) from None
    return Response(pdf, media_type="application/pdf", headers={
        "Content-Disposition": f'inline; filename="session-{sid}-report.pdf"'})


async def report_pdf_of(request: Request, sid: int) -> bytes:
    """Session ``sid``'s report PDF: the stored one (read in a worker thread), else drawn by
    the report workers, ahead of the queued ones, awaited without blocking the event loop.
    ReportUnavailable (naming why) when they cannot make it."""
    stored = await in_thread(lambda: stored_session_report(
        request.app.state.storage.thread_db(), sid))
    if stored is not None:
        return stored
    renderer = request.app.state.reports
    try:
        # shielded: a caller that goes away must not cancel the job others may share
        return await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(renderer.render(sid))),
                                      renderer.timeout_s * renderer.attempts + 5)
    except TimeoutError:
        raise ReportUnavailable(f"the report of session {sid} was not made in time") from None


@router.get("/sessions/{sid}/metrics", summary="The session's outcome metrics (JSON, or CSV "
            "with ?format=csv or Accept: text/csv)",
            responses={200: {"content": {"application/json": {}, "text/csv": {}},
                             "description": "the metrics"}})
async def metrics(sid: SessionId, request: Request, db: Db, principal: Reader,
                  format: str | None = None):
    if format not in (None, "json", "csv"):
        raise InvalidInput("format", format, "json or csv")
    session_store.require_session(db, sid)
    document = await in_thread(lambda: _outcomes(request, sid))
    if format == "csv" or (format is None and "text/csv" in request.headers.get("accept", "")):
        return Response(metrics_csv(sid, document), media_type="text/csv", headers={
            "Content-Disposition": f'attachment; filename="session-{sid}-metrics.csv"'})
    return json_response({"session_id": sid, "metrics": document})


def _outcomes(request: Request, sid: int) -> dict:
    db = request.app.state.storage.thread_db()
    return outcomes(db, load_record(db, sid))


@router.post("/sessions/{sid}/fhir-push", status_code=201,
             summary="Push the finished session to the configured FHIR server (transaction "
                     "Bundle, retried with back-off); answers the stored record",
             responses={422: {"description": "the session has not finished, or no FHIR server "
                                             "is configured (fhir_push_url)"}})
async def fhir_push(sid: SessionId, request: Request, db: Db, principal: ClinicianWriter):
    settings = request.app.state.settings
    session = session_store.require_session(db, sid)
    url = settings.fhir_push_url
    if not url:
        raise InvalidInput("fhir_push_url", None, "the URL of a FHIR server's base, set in the "
                           "console's settings before pushing")
    try:
        record = await in_thread(lambda: push_session(
            request.app.state.storage.thread_db(), sid, url=url, created_by=principal.label,
            attempts=settings.fhir_push_attempts, backoff_s=settings.fhir_push_backoff_s,
            timeout_s=settings.fhir_push_timeout_s, pdf_of=request.app.state.reports.pdf))
    except ReportUnavailable as exc:          # nothing was sent: the Bundle needs the PDF
        raise HTTPException(503, f"{exc}; nothing was pushed; try again later",
                            headers={"Retry-After": "5"}) from None
    with write_transaction(db):
        audit(request, db, principal, "session.fhir_push", patient_id=session["patient_id"],
              after={"push": record["id"], "status": record["status"], "url": url})
    return json_response(record, 201)


@router.get("/sessions/{sid}/fhir-pushes", summary="The session's FHIR push records")
async def fhir_pushes(sid: SessionId, db: Db, principal: Reader):
    session_store.require_session(db, sid)
    return json_response({"pushes": report_store.list_pushes(db, sid)})
