"""``/patients/{pid}/exercises`` and ``/exercises/{id}``: a patient's custom exercises.

Made from a motion capture (multipart: ``file`` a .c3d or Qualisys .tsv, ``markers`` the JSON
map role -> label, ``robot``, optional ``name`` and ``fit_fraction``) or composed from postures
(JSON keyframes in anatomical degrees). Either way the exercise is planned within the patient's
current ROM (else the device limits) through the one limit checker before it is saved; with
``preview`` it is planned and shown, not saved. A prescription names it by ``custom-<id>``.
"""

from __future__ import annotations

import email.parser
import email.policy
import json
import math
import tempfile
from pathlib import Path

import numpy as np
from fastapi import APIRouter, Request
from fastapi.exceptions import RequestValidationError
from pydantic import Field, ValidationError

from app.api.context import Db, audit, in_thread
from app.api.responses import json_response
from app.api.schemas.common import FiniteFloat, Input, PathId, Text
from app.api.security import ClinicianWriter, Reader
from app.exceptions import InvalidInput
from app.mocap.custom_exercise import template_from_record, template_toml
from app.prescribing import rom_profile
from app.prescribing.robots import check_side, fitted_robot, robot_by_id
from app.storage import custom_exercises as store
from app.storage import patients as patient_store
from app.storage import write_transaction
from app.trajectory import RomProfile, plan_exercise

router = APIRouter(tags=["custom exercises"])
PatientId = PathId("patient")
ExerciseId = PathId("custom exercise")
PREVIEW_RATE_HZ = 50.0
_MAX_GHOST_SAMPLES = 3000


class ComposedKeyframe(Input):
    name: Text(60) | None = None
    posture_deg: dict[Text(40), FiniteFloat] = Field(description="anatomical degrees per "
                                                     "joint id (left out: neutral)")
    move_s: FiniteFloat = Field(gt=0, le=600, description="time of the move arriving here "
                                "(the first keyframe's: the move that closes the cycle)")
    stop: bool = False
    dwell_s: FiniteFloat = Field(0.0, ge=0, le=60)


class ComposedExercise(Input):
    robot: Text(40)
    name: Text(200)
    keyframes: list[ComposedKeyframe] = Field(min_length=2, max_length=200)
    preview: bool = False


_BODY = {"requestBody": {"required": True, "content": {
    "application/json": {"schema": ComposedExercise.model_json_schema()},
    "multipart/form-data": {"schema": {"type": "object", "required": ["file", "markers",
                                                                      "robot"],
                                       "properties": {
        "file": {"type": "string", "format": "binary"},
        "markers": {"type": "string", "description": "JSON object role -> label"},
        "robot": {"type": "string"}, "name": {"type": "string"},
        "fit_fraction": {"type": "number"}, "preview": {"type": "boolean"}}}}}}}


@router.post("/patients/{pid}/exercises", status_code=201, openapi_extra=_BODY,
             summary="Save a custom exercise: from a motion capture, or composed from postures",
             responses={422: {"description": "bad input, an unknown marker label, or a motion "
                                             "beyond the ROM (names joint, time, angle)"}})
async def create_exercise(pid: PatientId, request: Request, db: Db,
                          principal: ClinicianWriter):
    patient = patient_store.require_patient(db, pid)
    kind = request.headers.get("content-type", "")
    body = await request.body()
    if kind.startswith("multipart/form-data"):
        fields, upload = _multipart(kind, body)
        robot = robot_by_id(fields.get("robot", ""))
        check_side(robot, patient)
        rom = _rom(db, pid, robot)
        fit = _fraction(fields.get("fit_fraction"))
        markers = _markers(fields.get("markers"))
        result = await in_thread(_import, upload, robot, markers, rom, fit)
        name = fields.get("name") or upload[0]
        record = result.exercise_record(name)
        preview = fields.get("preview", "").lower() in ("1", "true", "yes")
        extra = {"import": {k: v for k, v in result.document(plan_rate_hz=1.0).items()
                            if k in ("source", "gaps", "glenohumeral_centre", "segments_m",
                                     "unreachable", "put_on_limit")},
                 "fit": [c.describe() for c in result.plan.fit]}
    else:
        try:
            composed = ComposedExercise.model_validate_json(body or b"{}")
        except ValidationError as exc:
            raise RequestValidationError(exc.errors()) from None
        robot = robot_by_id(composed.robot)
        check_side(robot, patient)
        for i, k in enumerate(composed.keyframes):
            for joint in k.posture_deg:
                if joint not in robot.joint_names:
                    raise InvalidInput(f"keyframes[{i}].posture_deg", joint,
                                       "joint ids of " + robot.id + ": "
                                       + ", ".join(robot.joint_names))
        record = {"name": composed.name, "robot": robot.id, "source_kind": "composed",
                  "keyframes": [{"name": k.name or f"k{i}", "move_s": k.move_s, "stop": k.stop,
                                 "dwell_s": k.dwell_s,
                                 "posture_deg": {j: k.posture_deg.get(j, 0.0)
                                                 for j in robot.joint_names}}
                                for i, k in enumerate(composed.keyframes)]}
        preview, extra = composed.preview, {}
    draft = {"id": 0, "patient_id": pid, "version": 0, "source_name": None,
             "source_sha256": None, **record}
    rom = _rom(db, pid, robot)
    planned = await in_thread(_plan, draft, patient, robot.id, rom)
    if preview:
        return json_response({**_document(draft, with_captured=True), "id": None,
                              "exercise": None, **planned, **extra})
    with write_transaction(db):
        saved = store.create_custom_exercise(db, patient_id=pid, created_by=principal.label,
                                             **record)
        audit(request, db, principal, "exercise.create", patient_id=pid,
              after=_document(saved, with_captured=False))
    return json_response({**_document(saved, with_captured=True), **planned, **extra}, 201)


class Demonstrated(Input):
    """A demonstration (transparent mode, the arm moved by the patient or the clinician): the
    recorded joint angles ``t_s``, ``q_deg`` (robot joint coordinates, as ``q_deg.<joint>`` in
    the samples), or a session of the patient whose motion-phase samples are the
    demonstration."""

    robot: Text(40)
    name: Text(200)
    session_id: int | None = Field(None, ge=1)
    t_s: list[FiniteFloat] | None = Field(None, min_length=2, max_length=400_000)
    q_deg: list[list[FiniteFloat]] | None = Field(None, max_length=400_000)
    preview: bool = False


@router.post("/patients/{pid}/exercises/demonstrations", status_code=201,
             summary="Save a demonstrated motion as a custom exercise (source_kind "
             "demonstration), through the keyframe pipeline")
async def create_demonstration(pid: PatientId, body: Demonstrated, request: Request, db: Db,
                               principal: ClinicianWriter):
    from app.interaction.teaching import exercise_from_demonstration, exercise_from_motion
    patient = patient_store.require_patient(db, pid)
    robot = robot_by_id(body.robot)
    check_side(robot, patient)
    fitted = fitted_robot(robot.id, patient_store.segments_m(patient))
    rom_row = _rom(db, pid, robot)
    rom = RomProfile.for_robot(fitted) if rom_row is None else rom_profile(fitted, rom_row)
    if (body.session_id is None) == (body.t_s is None or body.q_deg is None):
        raise InvalidInput("session_id/t_s", None, "either session_id or both t_s and q_deg")
    if body.session_id is not None:
        samples = _session_samples(db, pid, body.session_id, robot)
        shown = await in_thread(exercise_from_demonstration, samples, fitted, rom,
                                name=body.name)
        source = f"session {body.session_id}"
    else:
        if len(body.q_deg) != len(body.t_s) or any(len(r) != robot.dof for r in body.q_deg):
            raise InvalidInput("q_deg", f"{len(body.q_deg)} rows", f"{len(body.t_s)} rows "
                               f"(one per t_s) of {robot.dof} joint angles [deg]")
        q = np.radians(np.asarray(body.q_deg, float))
        shown = await in_thread(exercise_from_motion, body.t_s, q, fitted, rom, name=body.name)
        source = "recorded samples"
    record = {"name": body.name, "robot": robot.id, "source_kind": "demonstration",
              "source_name": source, "keyframes": shown.keyframes, "captured": shown.captured}
    draft = {"id": 0, "patient_id": pid, "version": 0, "source_sha256": None, **record}
    planned = await in_thread(_plan, draft, patient, robot.id, rom_row)
    if body.preview:
        return json_response({**_document(draft, with_captured=True), "id": None,
                              "exercise": None, **planned})
    with write_transaction(db):
        saved = store.create_custom_exercise(db, patient_id=pid, created_by=principal.label,
                                             **record)
        audit(request, db, principal, "exercise.create", patient_id=pid,
              after=_document(saved, with_captured=False))
    return json_response({**_document(saved, with_captured=True), **planned}, 201)


def _session_samples(db, pid: int, sid: int, robot):
    from app.storage import prescriptions, samples, sessions
    session = sessions.require_session(db, sid)
    ran_on = prescriptions.require_prescription(db, session["prescription_id"])["robot"]
    if session["patient_id"] != pid or ran_on != robot.id:
        raise InvalidInput("session_id", sid, f"a session of patient {pid} on {robot.id}")
    return samples.read_samples(db, sid, robot.dof)


@router.get("/patients/{pid}/exercises", summary="The patient's custom exercises, newest first")
async def list_exercises(pid: PatientId, db: Db, principal: Reader):
    patient_store.require_patient(db, pid)
    rows = store.list_custom_exercises(db, patient_id=pid)
    return json_response({"exercises": [_document(r, with_captured=False) for r in rows]})


@router.get("/exercises/{exercise_id}", summary="A custom exercise: its source, captured "
            "angles, keyframes, and the same in the templates' TOML shape")
async def get_exercise(exercise_id: ExerciseId, db: Db, principal: Reader):
    record = store.require_custom_exercise(db, exercise_id)
    document = _document(record, with_captured=True)
    document["toml"] = template_toml(template_from_record(record))
    return json_response(document)


def _document(record: dict, *, with_captured: bool) -> dict:
    out = {"id": record["id"], "exercise": f"{store.CUSTOM_PREFIX}{record['id']}",
           "patient_id": record["patient_id"], "name": record["name"],
           "version": record["version"], "robot": record["robot"],
           "source": {"kind": record["source_kind"], "file": record.get("source_name"),
                      "sha256": record.get("source_sha256")},
           "marker_map": record.get("marker_map"), "segments_m": record.get("segments_m"),
           "keyframes": record["keyframes"], "created_by": record.get("created_by"),
           "created_at": record.get("created_at")}
    if with_captured and record.get("captured"):
        captured = record["captured"]
        step = max(1, math.ceil(len(captured["t_s"]) / _MAX_GHOST_SAMPLES))
        out["captured"] = {"t_s": captured["t_s"][::step],
                           "anatomical_deg": captured["anatomical_deg"][::step]}
    return out


def _rom(db, pid: int, robot) -> dict | None:
    return patient_store.current_rom(db, pid, robot.id)


def _plan(draft: dict, patient: dict, robot_id: str, rom_row: dict | None) -> dict:
    """The exercise planned as a prescription would plan it (1 kHz validation), for preview."""
    robot = fitted_robot(robot_id, patient_store.segments_m(patient))
    rom = RomProfile.for_robot(robot) if rom_row is None else rom_profile(robot, rom_row)
    plan = plan_exercise(robot, template_from_record(draft), rom=rom)
    samples = plan.sample(PREVIEW_RATE_HZ)
    return {"rom": "the patient's current ROM" if rom_row else
            "the device limits (the patient has no ROM profile on this robot)",
            "plan": {"duration_s": plan.duration_s, "rate_hz": PREVIEW_RATE_HZ,
                     "joints": list(robot.joint_names), "t_s": samples.t_s.tolist(),
                     "q_deg": np.degrees(samples.q).tolist(),
                     "anatomical_deg": np.degrees(robot.anatomical_from_q(samples.q)).tolist(),
                     "adjustments": list(plan.adjustments),
                     "validated_at_hz": plan.validated.rate_hz}}


def _import(upload: tuple[str, bytes], robot, markers, rom_row, fit):
    from app.mocap import import_motion
    name, content = upload
    suffix = Path(name).suffix.lower()
    with tempfile.TemporaryDirectory() as directory:
        path = Path(directory) / f"upload{suffix}"
        path.write_bytes(content)
        rom = None if rom_row is None else rom_profile(robot, rom_row)
        return import_motion(path, robot, markers, rom=rom, fit_fraction=fit,
                             source_name=Path(name).name)


def _multipart(content_type: str, body: bytes) -> tuple[dict[str, str], tuple[str, bytes]]:
    """The form's text fields and the uploaded file (name, bytes)."""
    message = email.parser.BytesParser(policy=email.policy.HTTP).parsebytes(
        b"Content-Type: " + content_type.encode("latin-1") + b"\r\n\r\n" + body)
    fields, upload = {}, None
    for part in message.iter_parts() if message.is_multipart() else ():
        name = part.get_param("name", header="content-disposition")
        if name == "file":
            upload = (part.get_filename() or "upload", part.get_payload(decode=True) or b"")
        elif name:
            fields[name] = (part.get_payload(decode=True) or b"").decode("utf-8", "replace")
    if upload is None:
        raise InvalidInput("file", None, "a multipart part 'file' holding a .c3d or Qualisys "
                           ".tsv recording")
    return fields, upload


def _markers(text: str | None) -> dict[str, str]:
    try:
        value = json.loads(text or "")
    except json.JSONDecodeError:
        value = None
    if not isinstance(value, dict) or not all(isinstance(v, str) for v in value.values()):
        raise InvalidInput("markers", text, 'a JSON object role -> label, e.g. '
                           '{"sternum": "Subject:IJ", …}')
    return value


def _fraction(text: str | None) -> float | None:
    if text in (None, ""):
        return None
    try:
        value = float(text)
    except ValueError:
        raise InvalidInput("fit_fraction", text, "a fraction > 0 and <= 1") from None
    if not (math.isfinite(value) and 0 < value <= 1):
        raise InvalidInput("fit_fraction", text, "a fraction > 0 and <= 1")
    return value
