"""A session with everything stored about it, and its outcome metrics (computed once, stored).

Metrics of a finished session are a pure function of its stored samples, prescription and
safety events, so they are stored after the first computation (``session_outcomes``, keyed by
the metrics version); a session still running is computed afresh each time and never stored.
"""

from __future__ import annotations

from dataclasses import dataclass

from app.metrics import METRICS_VERSION, SessionSignals, session_outcomes
from app.prescribing.exercise_names import exercise_name
from app.prescribing.robots import fitted_robot
from app.storage import patients as patient_store
from app.storage import prescriptions as prescription_store
from app.storage import reports as report_store
from app.storage import samples as sample_store
from app.storage import sessions as session_store
from app.storage import users as user_store
from app.storage import write_transaction

FINISHED = ("completed", "stopped", "aborted", "interrupted")


@dataclass(frozen=True)
class SessionRecord:
    """A stored session (row dicts as the storage returns them), its fitted robot and the name
    of its exercise."""

    session: dict
    prescription: dict
    patient: dict
    events: list[dict]
    robot: object
    exercise_name: str

    @property
    def id(self) -> int:
        return self.session["id"]

    @property
    def finished(self) -> bool:
        return self.session["status"] in FINISHED

    def signals(self, db) -> SessionSignals:
        return SessionSignals.from_block(sample_store.read_samples(db, self.id,
                                                                   self.robot.dof))


def load_record(db, sid: int) -> SessionRecord:
    """The session ``sid`` (NotFound when there is none) with its prescription and patient."""
    session = session_store.require_session(db, sid)
    prescription = prescription_store.require_prescription(db, session["prescription_id"])
    return SessionRecord(session=session, prescription=prescription,
                         patient=patient_store.require_patient(db, session["patient_id"]),
                         events=session_store.safety_events(db, sid),
                         robot=fitted_robot(prescription["robot"], prescription["segments_m"]),
                         exercise_name=exercise_name(db, prescription["exercise"]))


def compute_outcomes(db, record: SessionRecord) -> dict:
    return session_outcomes(record.signals(db), record.robot,
                            rom_joints=record.prescription["rom"].get("joints", {}),
                            events=record.events)


def outcomes_for(db, records: list[SessionRecord]) -> dict[int, dict]:
    """{session id: metrics} for ``records``: stored ones read, missing ones computed (and
    stored when the session has finished)."""
    stored = report_store.stored_outcomes(db, [r.id for r in records if r.finished],
                                          METRICS_VERSION)
    missing = [r for r in records if r.id not in stored]
    computed = {r.id: compute_outcomes(db, r) for r in missing}
    finished = [r for r in missing if r.finished]
    if finished:
        with write_transaction(db):
            for r in finished:
                report_store.store_outcome(db, r.id, METRICS_VERSION, computed[r.id])
    return {**stored, **computed}


def outcomes(db, record: SessionRecord) -> dict:
    return outcomes_for(db, [record])[record.id]


def patient_records(db, patient_id: int, *, up_to: int | None = None) -> list[SessionRecord]:
    """The patient's sessions in id order (up to session ``up_to`` when given), each loaded."""
    sessions = sorted(session_store.list_sessions(db, patient_id=patient_id),
                      key=lambda s: s["id"])
    prescriptions: dict[int, tuple[dict, object, str]] = {}
    patient = patient_store.require_patient(db, patient_id)
    records = []
    for session in sessions:
        if up_to is not None and session["id"] > up_to:
            break
        rx_id = session["prescription_id"]
        if rx_id not in prescriptions:
            rx = prescription_store.require_prescription(db, rx_id)
            prescriptions[rx_id] = (rx, fitted_robot(rx["robot"], rx["segments_m"]),
                                    exercise_name(db, rx["exercise"]))
        rx, robot, name = prescriptions[rx_id]
        records.append(SessionRecord(session=session, prescription=rx, patient=patient,
                                     events=session_store.safety_events(db, session["id"]),
                                     robot=robot, exercise_name=name))
    return records


def user_index(db) -> dict[str, dict]:
    """Users by name (for resolving the ``user:NAME`` labels records carry)."""
    return {u["username"]: u for u in user_store.list_users(db)}


def clinician_of(db, session: dict, users: dict[str, dict] | None = None) -> dict:
    """Who ran the session: ``{"label", "username", "user_id"}`` (user_id None for a token);
    ``users`` from :func:`user_index` saves a query per call."""
    kind, _, name = session["created_by"].partition(":")
    user = (users if users is not None else user_index(db)).get(name) if kind == "user" else None
    return {"label": session["created_by"], "username": name if kind == "user" else None,
            "user_id": user["id"] if user else None}
