"""The FHIR facade's reads, searches and ``$everything``, from stored data.

A patient's resources are built together (``PatientResources``), since they share the
session records and outcome metrics: a Procedure per session, a DiagnosticReport and the
Observations per finished session, a ServiceRequest per prescription, and the Practitioners and
Devices they reference. A DiagnosticReport references its session's report PDF (``Binary``
under the facade's base URL, drawn by the report workers on its first read): building these
resources never draws a PDF, so ``$everything``, searches and exports answer in a time bounded
by the stored data, whatever has been drawn yet.
"""

from __future__ import annotations

import re

from app.fhir import resources
from app.fhir.observations import session_observations
from app.fhir.outcome import FhirError
from app.fhir.search import (code_filters, code_matches, date_filters, date_matches,
                             last_updated_matches)
from app.reports.record import (FINISHED, clinician_of, outcomes_for, patient_records,
                                user_index)
from app.reports.service import stored_sizes
from app.storage import NotFound
from app.storage import patients as patient_store
from app.storage import prescriptions as prescription_store
from app.storage import sessions as session_store
from app.storage import users as user_store

SEARCHABLE = {"Observation": ("patient", "date", "code", "_lastUpdated"),
              "Procedure": ("patient", "date", "_lastUpdated"),
              "DiagnosticReport": ("patient", "date", "_lastUpdated"),
              "ServiceRequest": ("patient", "_lastUpdated")}
# Resource types in a patient's compartment (Patient-level export); the rest are system-level.
PATIENT_COMPARTMENT = ("Patient", "ServiceRequest", "Procedure", "Observation",
                       "DiagnosticReport")
READABLE = ("Patient", "Practitioner", "Device", "ServiceRequest", "Procedure", "Observation",
            "DiagnosticReport")
DEVICES = tuple(f"{robot}{twin}" for robot in resources.ROBOT_NAMES for twin in ("", "-twin"))
_ID = re.compile(r"^[A-Za-z0-9\-.]{1,64}$")


def _period(resource: dict) -> tuple[str, str] | None:
    for key in ("effectivePeriod", "performedPeriod"):
        if key in resource:
            period = resource[key]
            return period["start"], period.get("end", period["start"])
    for key in ("effectiveDateTime", "authoredOn"):
        if key in resource:
            return resource[key], resource[key]
    return None


class PatientResources:
    """All FHIR resources of one patient. Each finished session's DiagnosticReport references
    its PDF as ``{base_url}/Binary/{sid}-report``; the PDFs in ``inline`` ({session id: PDF},
    for a push) are carried in the resource too."""

    def __init__(self, db, patient_id: int, *, base_url: str | None,
                 inline: dict[int, bytes] | None = None):
        self.patient = patient_store.require_patient(db, patient_id)
        users = user_index(db)
        history = patient_records(db, patient_id)
        metrics = outcomes_for(db, [r for r in history if r.finished])
        sizes = stored_sizes(db, history)
        inline = inline or {}
        self.by_type: dict[str, list[dict]] = {t: [] for t in READABLE}
        self.by_type["Patient"].append(resources.patient(self.patient))
        practitioners, devices = set(), set()
        for rx in prescription_store.list_prescriptions(db, patient_id=patient_id)[::-1]:
            full = next((r.prescription for r in history if r.prescription["id"] == rx["id"]),
                        None) or prescription_store.require_prescription(db, rx["id"])
            requester = clinician_of(db, {"created_by": full["created_by"]}, users)
            practitioners.add(requester["user_id"])
            self.by_type["ServiceRequest"].append(resources.service_request(full,
                                                                            requester=requester))
        for record in history:
            performer = clinician_of(db, record.session, users)
            practitioners.add(performer["user_id"])
            devices.add(resources.device_id(record.prescription["robot"], record.session["driver"]))
            self.by_type["Procedure"].append(resources.procedure(record, performer=performer))
            if not record.finished:
                continue
            observations = session_observations(record, metrics[record.id],
                                                performer=resources.performer_ref(performer))
            self.by_type["Observation"].extend(observations)
            form = resources.report_form(record, base_url=base_url, pdf=inline.get(record.id),
                                         size=sizes.get(record.id))
            self.by_type["DiagnosticReport"].append(resources.diagnostic_report(
                record, form=form, performer=performer,
                observation_ids=[o["id"] for o in observations],
                conclusion=_conclusion(record, metrics[record.id])))
        self.by_type["Practitioner"] = [resources.practitioner(user_store.require_user(db, uid))
                                        for uid in sorted(u for u in practitioners if u)]
        self.by_type["Device"] = [resources.device(d) for d in sorted(devices)]

    def everything(self) -> list[dict]:
        order = ("Patient", "ServiceRequest", "Procedure", "Observation", "DiagnosticReport",
                 "Practitioner", "Device")
        return [r for t in order for r in self.by_type[t]]

    def search(self, resource_type: str, params: dict[str, list[str]]) -> list[dict]:
        found = self.by_type[resource_type]
        if params.get("date"):
            filters = date_filters(params["date"])
            found = [r for r in found if (p := _period(r)) and date_matches(*p, filters)]
        if params.get("code"):
            groups = code_filters(params["code"])
            found = [r for r in found if code_matches(r.get("code", {}), groups)]
        if params.get("_lastUpdated"):
            filters = date_filters(params["_lastUpdated"], name="_lastUpdated")
            found = [r for r in found if last_updated_matches(r, filters)]
        return found


def search(db, resource_type: str, params: dict[str, list[str]], *,
           patient: int | None, base_url: str | None) -> list[dict]:
    """``GET /fhir/{type}?...``: of one patient, or of every patient (in id order) without
    ``patient``."""
    date_filters(params.get("date", []))                  # bad values: 400 before any work
    date_filters(params.get("_lastUpdated", []), name="_lastUpdated")
    code_filters(params.get("code", []))
    pids = [patient] if patient is not None else patient_store.patient_ids(db)
    found: list[dict] = []
    for pid in pids:
        try:
            found.extend(PatientResources(db, pid, base_url=base_url).search(resource_type,
                                                                             params))
        except NotFound:
            continue
    return found


def _conclusion(record, metrics: dict) -> str:
    s, hand, track = record.session, metrics["hand"], metrics["tracking"]
    parts = [f"session {s['id']} {s['status']}", f"{record.prescription['exercise']} on "
             f"{record.prescription['robot']} ({s['driver']})"]
    if metrics["motion_samples"] > 1:
        parts.append(f"tracking RMS {track['rms_deg']:.3f} deg" if track["rms_deg"] is not None
                     else "no tracking data")
        if hand["sparc"] is not None:
            parts.append(f"SPARC {hand['sparc']:.3f} over {hand['movements']} movement(s)")
    parts.append(f"{metrics['safety_events']['count']} safety event(s)")
    return "; ".join(parts)


def _check_id(resource_type: str, rid: str) -> None:
    if not _ID.match(rid):
        raise FhirError(404, f"no {resource_type} {rid!r}: FHIR ids are 1-64 letters, digits, "
                             "'-' or '.'")


def report_session(db, rid: str) -> int:
    """The finished session whose report PDF is ``Binary/rid`` (``{sid}-report``); FhirError
    404 naming the form of the id otherwise."""
    _check_id("Binary", rid)
    head, _, tail = rid.partition("-")
    session = session_store.get_session(db, int(head)) if head.isdigit() and \
        tail == "report" else None
    if session is None:
        raise FhirError(404, f"no Binary/{rid}; a report's PDF is Binary/{{session id}}-report "
                             "(its DiagnosticReport's presentedForm.url)")
    if session["status"] not in FINISHED:
        raise FhirError(404, f"no Binary/{rid}: session {head} is {session['status']}; a report "
                             "exists once the session has finished (" + ", ".join(FINISHED) + ")")
    return session["id"]


def patient_of(db, resource_type: str, rid: str) -> int:
    """The patient whose resources contain ``resource_type/rid`` (FhirError 404 if none)."""
    _check_id(resource_type, rid)
    head = rid.split("-", 1)[0]
    if not head.isdigit():
        raise FhirError(404, f"no {resource_type}/{rid}")
    key = int(head)
    if resource_type == "Patient":
        row = patient_store.get_patient(db, key)
    elif resource_type == "ServiceRequest":
        row = prescription_store.get_prescription(db, key)
        row = row and {"id": row["patient_id"]}
    else:
        row = session_store.get_session(db, key)
        row = row and {"id": row["patient_id"]}
    if row is None:
        raise FhirError(404, f"no {resource_type}/{rid}")
    return row["id"]


def read(db, resource_type: str, rid: str, *, base_url: str | None) -> dict:
    """``GET /fhir/{type}/{id}``."""
    if resource_type not in READABLE:
        raise FhirError(404, f"{resource_type!r} is not served here; resource types: "
                             + ", ".join(READABLE), code="not-supported")
    if resource_type == "Device":
        if rid not in DEVICES:
            raise FhirError(404, f"no Device/{rid}; devices: {', '.join(DEVICES)}")
        return resources.device(rid)
    if resource_type == "Practitioner":
        _check_id(resource_type, rid)
        user = user_store.get_user(db, int(rid)) if rid.isdigit() else None
        if user is None:
            raise FhirError(404, f"no Practitioner/{rid}")
        return resources.practitioner(user)
    pid = patient_of(db, resource_type, rid)
    if resource_type == "Patient":
        return resources.patient(patient_store.require_patient(db, pid))
    bundle = PatientResources(db, pid, base_url=base_url)
    match = next((r for r in bundle.by_type[resource_type] if r["id"] == rid), None)
    if match is None:
        raise FhirError(404, f"no {resource_type}/{rid}")
    return match
