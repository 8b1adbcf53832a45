"""FHIR R4 resources built from stored rows: Patient, Practitioner, Device, ServiceRequest,
Procedure, DiagnosticReport. Observations are in :mod:`app.fhir.observations`.

Ids: a patient's FHIR id is its pid (CONTRACT.md), a Practitioner's the user id, a
ServiceRequest's the prescription id, a Procedure's and a DiagnosticReport's the session id;
Devices are ``exo6``/``exo7`` (the robot) and ``exo6-twin``/``exo7-twin`` (its digital twin).
References are relative (``Patient/12``).
"""

from __future__ import annotations

import base64
import hashlib

from app.fhir import codes

PROCEDURE_STATUS = {"pending": "preparation", "running": "in-progress", "completed": "completed",
                    "stopped": "stopped", "aborted": "not-done", "interrupted": "stopped"}
# The record's sex maps one to one onto FHIR's administrative gender (its value set is the same
# four codes); a record without it has no Patient.gender, not "unknown".
GENDER_OF_SEX = {"female": "female", "male": "male", "other": "other", "unknown": "unknown"}
DEVICE_UPDATED = "2026-12-01T00:00:00+00:00"      # the robot models' definition (model files)
ROBOT_NAMES = {"exo6": "Cable-driven 6-DOF upper-limb exoskeleton",
               "exo7": "7-DOF serial upper-limb exoskeleton"}


def ref(resource_type: str, rid) -> dict:
    return {"reference": f"{resource_type}/{rid}"}


def session_updated(session: dict) -> str:
    """When a session's resources last changed: its end, else its start, else its creation
    (a session row changes only at those moments)."""
    return session.get("ended_at") or session.get("started_at") or session["created_at"]


def patient(row: dict) -> dict:
    resource = {"resourceType": "Patient", "id": str(row["id"]),
                "identifier": [{"system": codes.MRN_SYSTEM, "value": row["mrn"]}],
                "active": True, "name": [{"text": row["name"]}],
                "meta": {"lastUpdated": row["updated_at"]}}
    if row.get("sex"):
        resource["gender"] = GENDER_OF_SEX[row["sex"]]
    if row.get("birth_date"):
        resource["birthDate"] = row["birth_date"]
    return resource


def practitioner(user: dict) -> dict:
    return {"resourceType": "Practitioner", "id": str(user["id"]),
            "meta": {"lastUpdated": user["created_at"]},
            "identifier": [{"system": codes.USER_SYSTEM, "value": user["username"]}],
            "active": not user["disabled"], "name": [{"text": user["username"]}]}


def device_id(robot: str, driver: str) -> str:
    """The Device that moved (or simulated) the arm: the robot itself, or its twin."""
    return f"{robot}-twin" if driver == "twin" else robot


def device(did: str) -> dict:
    robot, _, twin = did.partition("-")
    name = ROBOT_NAMES[robot] + (" (digital twin, MuJoCo simulation)" if twin else "")
    return {"resourceType": "Device", "id": did, "status": "active",
            "meta": {"lastUpdated": DEVICE_UPDATED},
            "identifier": [{"system": codes.DEVICE_SYSTEM, "value": did}],
            "deviceName": [{"name": name, "type": "user-friendly-name"}],
            "modelNumber": robot,
            "type": {"text": "digital twin of a rehabilitation exoskeleton" if twin
                     else "upper-limb rehabilitation exoskeleton"}}


def exercise_concept(exercise: str) -> dict:
    return {"coding": [{"system": codes.EXERCISE_SYSTEM, "code": exercise,
                        "display": exercise.replace("_", " ")}],
            "text": f"robot-assisted exercise: {exercise.replace('_', ' ')}"}


def performer_ref(clinician: dict) -> dict:
    if clinician.get("user_id") is not None:
        return {**ref("Practitioner", clinician["user_id"]), "display": clinician["label"]}
    return {"display": clinician["label"]}


def service_request(rx: dict, *, requester: dict) -> dict:
    parameters = ", ".join(f"{k}={v}" for k, v in sorted(rx["parameters"].items()))
    rom = "; ".join(f"{j} {b['min_deg']:g}..{b['max_deg']:g} deg"
                    for j, b in rx["rom"].get("joints", {}).items())
    return {"resourceType": "ServiceRequest", "id": str(rx["id"]),
            "meta": {"lastUpdated": rx["created_at"]},
            "identifier": [{"system": codes.PRESCRIPTION_SYSTEM, "value": str(rx["id"])}],
            "status": "active", "intent": "order", "code": exercise_concept(rx["exercise"]),
            "subject": ref("Patient", rx["patient_id"]), "authoredOn": rx["created_at"],
            "requester": performer_ref(requester),
            "note": [{"text": f"robot {rx['robot']}; {parameters}"},
                     {"text": f"ROM snapshot (version {rx['rom'].get('version')}): {rom}"}]}


def procedure(record, *, performer: dict) -> dict:
    s, rx = record.session, record.prescription
    resource = {"resourceType": "Procedure", "id": str(s["id"]),
                "meta": {"lastUpdated": session_updated(s)},
                "identifier": [{"system": codes.SESSION_SYSTEM, "value": str(s["id"])}],
                "basedOn": [ref("ServiceRequest", rx["id"])],
                "status": PROCEDURE_STATUS[s["status"]], "code": exercise_concept(rx["exercise"]),
                "subject": ref("Patient", s["patient_id"]),
                "performer": [{"actor": performer_ref(performer)}],
                "usedReference": [ref("Device", device_id(rx["robot"], s["driver"]))]}
    if s.get("started_at"):
        resource["performedPeriod"] = {"start": s["started_at"],
                                       **({"end": s["ended_at"]} if s.get("ended_at") else {})}
    if s.get("stop_reason") and s["status"] == "completed":
        resource["note"] = [{"text": s["stop_reason"]}]
    elif s.get("stop_reason"):
        resource["statusReason"] = {"text": s["stop_reason"]}
    if record.finished:
        resource["report"] = [ref("DiagnosticReport", s["id"])]
    return resource


def binary_id(session_id) -> str:
    """The FHIR id of a session report's PDF, served as ``Binary/{id}``."""
    return f"{session_id}-report"


def report_form(record, *, base_url: str | None, pdf: bytes | None = None,
                size: int | None = None) -> dict:
    """The report's ``presentedForm``: the PDF by reference (``Binary/{sid}-report`` under
    ``base_url``, drawn on the first read if it is not stored yet) and, for a push, inline
    (``pdf``). ``size`` is that of the stored PDF when known; ``hash`` needs the bytes."""
    s = record.session
    form = {"contentType": "application/pdf"}
    if pdf is not None:
        form["data"] = base64.b64encode(pdf).decode("ascii")
        size = len(pdf)
        form["hash"] = base64.b64encode(hashlib.sha1(pdf).digest()).decode()
    if base_url is not None:
        form["url"] = f"{base_url}/Binary/{binary_id(s['id'])}"
    if size is not None:
        form["size"] = size
    form.update(title=f"session-{s['id']}-report.pdf",
                creation=s.get("ended_at") or s["created_at"])
    return form


def diagnostic_report(record, *, form: dict, performer: dict, observation_ids: list[str],
                      conclusion: str) -> dict:
    s = record.session
    issued = s.get("ended_at") or s["created_at"]
    resource = {"resourceType": "DiagnosticReport", "id": str(s["id"]),
                "meta": {"lastUpdated": session_updated(s)},
                "identifier": [{"system": codes.REPORT_SYSTEM, "value": str(s["id"])}],
                "basedOn": [ref("ServiceRequest", record.prescription["id"])],
                "status": "final",
                "code": {"coding": [codes.metric_coding("session-report")],
                         "text": "Robot-assisted upper-limb therapy session report"},
                "subject": ref("Patient", s["patient_id"]), "issued": issued,
                "performer": [performer_ref(performer)],
                "result": [ref("Observation", oid) for oid in observation_ids],
                "conclusion": conclusion, "presentedForm": [form]}
    if s.get("started_at"):
        resource["effectivePeriod"] = {"start": s["started_at"], "end": issued}
    else:
        resource["effectiveDateTime"] = issued
    return resource
