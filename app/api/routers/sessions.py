"""Sessions: start a prescription on a driver, watch it live, stop it at once, read its data.

A start re-plans the prescription against the patient's CURRENT ROM and the device limits (422
naming joint, time and angle when it no longer fits), then hands it to the controller process,
which rehearses it on the twin in fast mode and only then runs it (real-time twin by default).
Stop and e-stop go straight to the controller, before anything is written.
"""

from __future__ import annotations

import asyncio
import csv
import io
import math

from fastapi import APIRouter, HTTPException, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import StreamingResponse

from app.api.context import Db, audit, in_thread
from app.api.responses import json_response
from app.api.schemas.common import PathId
from app.api.schemas.sessions import ControllerOut, SessionOut, SessionStart, StopRequest
from app.api.security import (MOTION_SECURITY, Authenticated, MotionOperator, Principal,
                              Reader, authenticate_connection)
from app.exceptions import InvalidInput
from app.prescribing import plan_from_record
from app.prescribing.plans import rom_profile
from app.prescribing.robots import check_side, fitted_robot, patient_body_mass
from app.safety import limits_for
from app.safety.supervisor import ResumeRefused
from app.sessions.manager import SessionBusy
from app.sessions.runs import DriverSpec, RunRequest
from app.storage import write_transaction
from app.storage import patients as patient_store
from app.storage import prescriptions as prescription_store
from app.storage import sessions as store

router = APIRouter(tags=["sessions"])
SessionId = PathId("session")
PrescriptionId = PathId("prescription")
LIVE_IDLE_S = 1.0


def _manager(request_or_ws):
    manager = getattr(request_or_ws.app.state, "sessions", None)
    if manager is None or not manager.alive:
        raise HTTPException(503, "motion is not available: the controller is not running")
    return manager


def session_document(db, session: dict) -> dict:
    return {**session, "samples": store.count_samples(db, session["id"]),
            "events": store.safety_events(db, session["id"])}


@router.post("/prescriptions/{pid}/sessions", status_code=202, response_model=SessionOut,
             summary="Start a session: re-checked against the current ROM, rehearsed on the "
                     "twin, then run; answers at once with status pending",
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
    if body.driver == "canopen" and settings.driver != "canopen":
        raise InvalidInput("driver", body.driver, "twin (this console was started without "
                           "`rehab serve --driver canopen`)")
    prescription = prescription_store.require_prescription(db, pid)
    patient = patient_store.require_patient(db, prescription["patient_id"])
    robot = fitted_robot(prescription["robot"], prescription["segments_m"])
    check_side(robot, patient)
    rom_row = patient_store.current_rom(db, patient["id"], prescription["robot"])
    plan = await in_thread(plan_from_record, prescription, rom_row=rom_row)
    samples = await in_thread(plan.sample, settings.control_rate_hz)
    rom = rom_profile(robot, rom_row or prescription["rom"])
    limits = limits_for(robot, rom, interaction_max_nm=body.interaction_max_nm,   # ceilings
                        heartbeat_timeout_s=settings.heartbeat_timeout_s)
    mass, mass_source = patient_body_mass(patient)
    arm = {"body_mass_kg": mass, "body_mass_source": mass_source}
    twin = dict(robot_id=robot.id, segments_m=dict(robot.model.segments_m),
                patient_model=body.patient_model, body_mass_kg=mass,
                control_period_s=1.0 / settings.control_rate_hz)
    driver = DriverSpec(kind=body.driver, realtime=body.realtime, can={
        "interface": settings.can_interface, "channel": settings.can_channel}, **twin)
    with write_transaction(db):
        session = store.create_session(db, prescription_id=pid, patient_id=patient["id"],
                                       driver=body.driver, realtime=body.realtime,
                                       created_by=principal.label, metrics={"arm": arm})
        audit(request, db, principal, "session.start", patient_id=patient["id"],
              after={"session": session["id"], "prescription": pid, **body.model_dump(),
                     "arm": arm})
    run = RunRequest(session_id=session["id"], q=samples.q, qd=samples.qd, qdd=samples.qdd,
                     limits=limits, driver=driver,
                     dry_run=DriverSpec(kind="twin", realtime=False, **twin),
                     record_every=max(1, round(settings.control_rate_hz
                                               / settings.record_rate_hz)))
    try:
        manager.run(run)
    except SessionBusy as exc:
        with write_transaction(db):
            store.update_session(db, session["id"], status="aborted", stop_reason=str(exc))
        raise HTTPException(409, str(exc)) from None
    return json_response(session_document(db, store.require_session(db, session["id"])), 202)


@router.get("/sessions/{sid}", response_model=SessionOut, summary="A session: status, metrics, "
            "stop reason, safety events")
async def get_session(sid: SessionId, db: Db, principal: Reader):
    return json_response(session_document(db, store.require_session(db, sid)))


@router.post("/sessions/{sid}/stop", response_model=SessionOut,
             summary="Protective stop of this session (idempotent; any authenticated caller)")
async def stop_session(sid: SessionId, request: Request, db: Db, principal: Authenticated,
                       body: StopRequest | None = None):
    reason = (body.reason if body and body.reason else None) or f"stopped by {principal.label}"
    manager = getattr(request.app.state, "sessions", None)
    if manager is not None and manager.alive:
        manager.stop(sid, reason)                  # first: before any database work
    session = store.require_session(db, sid)
    with write_transaction(db):
        audit(request, db, principal, "session.stop", patient_id=session["patient_id"],
              before={"status": session["status"]}, after={"reason": reason})
    return json_response(session_document(db, session))


@router.post("/estop", response_model=ControllerOut,
             summary="Protective stop of all motion (idempotent; any authenticated caller)")
async def estop(request: Request, db: Db, principal: Authenticated,
                body: StopRequest | None = None):
    reason = (body.reason if body and body.reason else None) or \
        f"e-stop by {principal.label}"
    manager = getattr(request.app.state, "sessions", None)
    if manager is not None and manager.alive:
        manager.stop(None, reason)
    with write_transaction(db):
        audit(request, db, principal, "estop", after={"reason": reason})
    return json_response(_controller(request))


@router.get("/controller", response_model=ControllerOut, summary="The controller's state")
async def controller_state(request: Request, principal: Reader):
    return json_response(_controller(request))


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
        return {"alive": False, "active_session": None, "stopped_by": None}
    return {"alive": manager.alive, "active_session": manager.active,
            "stopped_by": manager.latched}


def _websocket_principal(websocket: WebSocket) -> Principal | None:
    """The caller of a websocket, or None (no, unknown or expired credentials)."""
    try:
        return authenticate_connection(websocket)
    except HTTPException:
        return None


_SAMPLE_CHANNELS = (("q", "q_deg", True), ("q_cmd", "q_cmd_deg", True),
                    ("qd", "qd_deg_s", True), ("qd_cmd", "qd_cmd_deg_s", True),
                    ("tau_motor", "tau_motor_nm", False),
                    ("tau_interaction", "tau_interaction_nm", False))


@router.get("/sessions/{sid}/samples", summary="The recorded time series (JSON, or CSV with "
            "?format=csv or Accept: text/csv)")
async def samples(sid: SessionId, request: Request, db: Db, principal: Reader,
                  format: str | None = None):
    session = store.require_session(db, sid)
    if format not in (None, "json", "csv"):
        raise InvalidInput("format", format, "json or csv")
    robot = fitted_robot(*_robot_of(db, session))
    wants_csv = format == "csv" or (format is None and "text/csv" in
                                    request.headers.get("accept", ""))
    rows = await in_thread(lambda: list(store.iter_samples(request.app.state.storage.connect(),
                                                           sid)))
    if wants_csv:
        return StreamingResponse(_csv(rows, robot.joint_names), media_type="text/csv",
                                 headers={"Content-Disposition":
                                          f'attachment; filename="session-{sid}.csv"'})
    doc = {"session_id": sid, "joints": list(robot.joint_names),
           "t_s": [r["t_s"] for r in rows], "phase": [r["phase"] for r in rows]}
    for column, name, angle in _SAMPLE_CHANNELS:
        doc[name] = [[_deg(v) if angle else v for v in r[column]] for r in rows]
    doc["anatomical_deg"] = [[_deg(v) for v in robot.anatomical_from_q(r["q"])] for r in rows]
    return json_response(doc)


def _robot_of(db, session: dict) -> tuple[str, dict]:
    prescription = prescription_store.require_prescription(db, session["prescription_id"])
    return prescription["robot"], prescription["segments_m"]


def _deg(v):
    return None if v is None else math.degrees(v)


def _csv(rows: list[dict], joints):
    out = io.StringIO()
    writer = csv.writer(out)
    header = ["k", "t_s", "phase"]
    for _, name, _ in _SAMPLE_CHANNELS:
        header += [f"{name}[{j}]" for j in joints]
    writer.writerow(header)
    for r in rows:
        line = [r["k"], r["t_s"], r["phase"]]
        for column, _, angle in _SAMPLE_CHANNELS:
            line += [_deg(v) if angle else v for v in r[column]]
        writer.writerow(line)
        if out.tell() > 1 << 16:
            yield out.getvalue()
            out.seek(0)
            out.truncate()
    yield out.getvalue()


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
            except asyncio.TimeoutError:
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
