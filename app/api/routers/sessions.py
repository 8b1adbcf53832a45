"""Sessions: start a prescription on a driver, watch it live, stop it at once, read its data.

A start re-plans the prescription against the patient's CURRENT ROM and the device limits (422
naming joint, time and angle when it no longer fits; checked from the segments' exact extremes,
so the request costs the same for 20 s and 30 minutes: :func:`app.sessions.preparation.prepare_run`,
the one way a run is prepared), then hands the trajectory's segments to
the controller process, which rehearses it on the twin in fast mode in a process of its own and
runs it on the real driver a stop's lead behind that rehearsal (real-time twin by default;
:mod:`app.sessions.rehearsal_ahead`).
Stop and e-stop go straight to the controller, before anything is written; their audit row is
written in a worker thread after the answer, so no stop waits for the disk or a write lock. Sample
downloads are encoded in processes of their own (:mod:`app.api.sample_export`), so no download
holds up the loop, the GIL or the heartbeat.
"""

from __future__ import annotations

import asyncio
import math

from fastapi import APIRouter, HTTPException, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import StreamingResponse
from starlette.background import BackgroundTask

from app.api.context import Db, audit, in_thread
from app.api.responses import json_response
from app.api.sample_export import (EVERY_N_MAX, FORMATS, MEDIA_TYPES, ExportFailed, Window,
                                   open_export)
from app.api.schemas.common import PathId
from app.api.schemas.sessions import ControllerOut, SessionOut, SessionStart, StopRequest
from app.api.security import (MOTION_SECURITY, Authenticated, MotionOperator, Principal,
                              Reader, authenticate_connection)
from app.exceptions import InvalidInput, OtherStation
from app.safety.supervisor import ResumeRefused
from app.sessions.manager import ControllerDown, SessionBusy
from app.sessions.preparation import Console, RunOptions, prepare_run
from app.storage import write_transaction
from app.storage import drive_references as reference_store
from app.storage import sessions as store

router = APIRouter(tags=["sessions"])
SessionId = PathId("session")
PrescriptionId = PathId("prescription")
LIVE_IDLE_S = 1.0


def _manager(request_or_ws):
    manager = getattr(request_or_ws.app.state, "sessions", None)
    if manager is None or not manager.alive:
        why = manager.unavailable() if manager is not None else "the controller is not running"
        raise HTTPException(503, f"motion is not available: {why}")
    return manager


def _send_stop(request: Request, session_id: int | None, reason: str) -> None:
    """The stop to the controller, or a 503 that says it was NOT delivered and why."""
    manager = getattr(request.app.state, "sessions", None)
    try:
        if manager is None:
            raise ControllerDown("this console runs without a controller")
        manager.stop(session_id, reason)
    except ControllerDown as exc:
        raise HTTPException(503, f"the stop was not delivered: {exc}. A controller that is "
                                 "not running commands nothing: the drives hold or remove "
                                 "power by themselves once its heartbeat stops. Check the "
                                 "patient and the arm.") from None


def _require_this_station(request: Request, session: dict) -> None:
    """A session of another station sharing the database: this console's controller does not
    run it, so a stop here cannot reach its arm: 409 naming the station that can."""
    here = request.app.state.settings.station
    if session["station"] is not None and session["station"] != here:
        raise OtherStation(session["id"], session["station"], here)


def session_document(db, session: dict) -> dict:
    return {**session, "samples": store.count_samples(db, session["id"]),
            "events": store.safety_events(db, session["id"])}


@router.post("/prescriptions/{pid}/sessions", status_code=202, response_model=SessionOut,
             summary="Start a session: re-checked against the current ROM, rehearsed on the "
                     "twin ahead of the real run; answers at once with status pending",
             responses={409: {"description": "another session is moving the arm"},
                        422: {"description": "the prescription no longer fits the ROM, or the "
                                             "robot is built for the patient's other arm "
                                             "(names side)"},
                        503: {"description": "the controller is not running"}},
             openapi_extra=MOTION_SECURITY)
async def start_session(pid: PrescriptionId, body: SessionStart, request: Request, db: Db,
                        principal: MotionOperator):
    manager = _manager(request)
    settings = request.app.state.settings
    storage = request.app.state.storage         # the worker thread's own connection
    prepared = await in_thread(lambda: prepare_run(storage.thread_db(), pid,
                                                   RunOptions(**body.model_dump()),
                                                   Console.of(settings)))
    patient = prepared.patient
    with write_transaction(db):
        session = store.create_session(db, prescription_id=pid, patient_id=patient["id"],
                                       driver=body.driver, realtime=body.realtime,
                                       created_by=principal.label,
                                       metrics=prepared.session_metrics(),
                                       station=settings.station)
        audit(request, db, principal, "session.start", patient_id=patient["id"],
              after={"session": session["id"], "prescription": pid, **body.model_dump(),
                     "arm": prepared.arm})
    run = prepared.request(session["id"])
    try:
        await in_thread(manager.run, run)
    except (SessionBusy, ControllerDown) as exc:
        with write_transaction(db):
            store.update_session(db, session["id"], status="aborted", stop_reason=str(exc))
        if isinstance(exc, SessionBusy):
            raise                               # 409 naming the session (field, value, allowed)
        raise HTTPException(503, str(exc)) from None
    return json_response(session_document(db, store.require_session(db, session["id"])), 202)


@router.get("/sessions/{sid}", response_model=SessionOut, summary="A session: status, metrics, "
            "stop reason, safety events")
async def get_session(sid: SessionId, db: Db, principal: Reader):
    return json_response(session_document(db, store.require_session(db, sid)))


@router.post("/sessions/{sid}/stop", response_model=SessionOut,
             summary="Protective stop of this session (idempotent; any authenticated caller)",
             responses={409: {"description": "the session runs at another station (named): "
                                             "only its console can stop its arm"},
                        503: {"description": "the stop was not delivered: no controller is up"}})
async def stop_session(sid: SessionId, request: Request, db: Db, principal: Authenticated,
                       body: StopRequest | None = None):
    reason = (body.reason if body and body.reason else None) or f"stopped by {principal.label}"
    try:
        _send_stop(request, sid, reason)           # first: before any database work
    except HTTPException:
        known = store.get_session(db, sid)
        if known is not None:
            _require_this_station(request, known)      # not ours: 409 naming whose, not 503
        raise
    session = store.require_session(db, sid)
    _require_this_station(request, session)
    document = await in_thread(lambda: session_document(
        request.app.state.storage.thread_db(), session))     # a count over many samples
    response = json_response(document)
    response.background = BackgroundTask(_record_stop, request, principal, "session.stop",
                                         patient_id=session["patient_id"],
                                         before={"status": session["status"]},
                                         after={"reason": reason})
    return response


@router.post("/estop", response_model=ControllerOut,
             summary="Emergency stop of all motion (idempotent; any authenticated caller)",
             responses={503: {"description": "the stop was not delivered: no controller is up"}})
async def estop(request: Request, db: Db, principal: Authenticated,
                body: StopRequest | None = None):
    reason = (body.reason if body and body.reason else None) or \
        f"e-stop by {principal.label}"
    _send_stop(request, None, reason)              # first: before any database work
    response = json_response(_controller(request))
    response.background = BackgroundTask(_record_stop, request, principal, "estop",
                                         after={"reason": reason})
    return response


def _record_stop(request: Request, principal, action: str, **details) -> None:
    """The stop's audit row, written in a worker thread just after the answer: the stop is
    already with the controller, and its answer does not wait for the disk or for the
    recorder's write lock."""
    own = request.app.state.storage.thread_db()
    with write_transaction(own):
        audit(request, own, principal, action, **details)


@router.get("/controller", response_model=ControllerOut, summary="The controller's state")
async def controller_state(request: Request, db: Db, principal: Reader):
    settings = request.app.state.settings
    station = settings.station
    # The stop path's state read: a console on the twin has no drives to reference and reads
    # nothing from the database here (a query on the loop waited behind four sample downloads:
    # 105 ms where the bound is 100); a CANopen console reads its station's few rows.
    references = [] if settings.driver != "canopen" else [
        {k: row[k] for k in _REFERENCE_FIELDS}
        for row in reference_store.current_references(db, station=station)]
    return json_response({**_controller(request), "station": station,
                          "drive_references": references})


_REFERENCE_FIELDS = ("robot", "joint", "node_id", "referenced", "method", "homing_method",
                     "zero_offset_counts", "by_whom", "at", "reason")


@router.post("/controller/resume", response_model=ControllerOut,
             summary="The explicit resume after a supervisor stop, ruled in the controller "
                     "process on the measured arm (409 naming the joint, angle and range when "
                     "refused); a signed-in clinician or admin only; audited either way",
             responses={409: {"description": "refused: a joint outside its limits or not "
                                             "finite, a drive fault, a session moving"}},
             openapi_extra=MOTION_SECURITY)
async def resume(request: Request, db: Db, principal: MotionOperator):
    manager = _manager(request)
    reply = await in_thread(manager.resume)
    with write_transaction(db):
        audit(request, db, principal, "controller.resume", after=reply)
    if not reply.get("resumed"):
        raise ResumeRefused(reply.get("reason", "refused"), field=reply.get("field", "resume"),
                            value=reply.get("value"), allowed=reply.get("allowed", ""))
    return json_response({**_controller(request), **reply})


def _controller(request: Request) -> dict:
    manager = getattr(request.app.state, "sessions", None)
    if manager is None:
        return {"alive": False, "active_session": None, "stopped_by": None,
                "down": "this console runs without a controller"}
    alive = manager.alive
    return {"alive": alive, "active_session": manager.active, "stopped_by": manager.latched,
            "down": None if alive else manager.unavailable(), "restarts": manager.restarts,
            "heartbeat_gap_max_ms": round(manager.heartbeat_gap_max_s * 1e3, 1)}


def _websocket_principal(websocket: WebSocket) -> Principal | None:
    """The caller of a websocket, or None (no, unknown or expired credentials)."""
    try:
        return authenticate_connection(websocket)
    except HTTPException:
        return None


@router.get("/sessions/{sid}/samples", summary="The recorded time series: JSON, CSV "
            "(?format=csv or Accept: text/csv) or Parquet (?format=parquet); a window with "
            "start_s, end_s, every_n")
async def samples(sid: SessionId, request: Request, db: Db, principal: Reader,
                  format: str | None = None, start_s: float | None = None,
                  end_s: float | None = None, every_n: int = 1):
    store.require_session(db, sid)
    if format not in (None, *FORMATS):
        raise InvalidInput("format", format, " or ".join(FORMATS))
    window = _window(start_s, end_s, every_n)
    if format is None:
        format = "csv" if "text/csv" in request.headers.get("accept", "") else "json"
    state = request.app.state
    if getattr(state, "sample_exports", None) is None:   # made on the loop that uses it
        state.sample_exports = asyncio.Semaphore(state.settings.sample_exports_max)
    try:
        body = await open_export(state.storage.path, sid, format, state.sample_exports, window)
    except ExportFailed as exc:
        raise HTTPException(500, str(exc)) from None
    headers = {} if format == "json" else {
        "Content-Disposition": f'attachment; filename="session-{sid}.{format}"'}
    return StreamingResponse(body, media_type=MEDIA_TYPES[format], headers=headers)


def _window(start_s: float | None, end_s: float | None, every_n: int) -> Window:
    """The query's window, or a 422 naming the field (NaN and infinities fail every check)."""
    for name, value in (("start_s", start_s), ("end_s", end_s)):
        if value is not None and not math.isfinite(value):
            raise InvalidInput(name, value, "a finite time [s]")
    if start_s is not None and end_s is not None and not end_s >= start_s:
        raise InvalidInput("end_s", end_s, f">= start_s ({start_s})")
    if not 1 <= every_n <= EVERY_N_MAX:
        raise InvalidInput("every_n", every_n, f"an integer from 1 to {EVERY_N_MAX}")
    return Window(start_s, end_s, every_n)


@router.websocket("/sessions/{sid}/live")
async def live(websocket: WebSocket, sid: int):
    """JSON messages {t_s, q_deg, q_cmd_deg, status} while the session runs, then its end."""
    principal = _websocket_principal(websocket)
    if principal is None or "read" not in principal.scopes:
        await websocket.close(code=4401 if principal is None else 4403)
        return
    db = websocket.app.state.storage.thread_db()
    session = store.get_session(db, sid)
    if session is None:
        await websocket.close(code=4404)
        return
    await websocket.accept()
    manager = getattr(websocket.app.state, "sessions", None)
    await websocket.send_json({"status": session["status"],
                               "stop_reason": session["stop_reason"]})
    if manager is None or session["status"] not in ("pending", "running"):
        await websocket.close()
        return
    queue = manager.subscribe(sid, asyncio.get_running_loop())
    gone = False
    try:
        while True:
            try:
                message = await asyncio.wait_for(queue.get(), LIVE_IDLE_S)
            except TimeoutError:
                current = store.get_session(db, sid)
                message = {"status": current["status"], "stop_reason": current["stop_reason"]}
            await websocket.send_json(message)
            if message.get("status") not in (None, "pending", "running"):
                break
    except WebSocketDisconnect:
        gone = True                                  # the page closed it: nothing to close
    finally:
        manager.unsubscribe(sid, queue)
    if not gone:
        await websocket.close()
