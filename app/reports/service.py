"""Session reports: made from stored data, stored with a fingerprint of their inputs.

A report depends on the patient's record, the session and its prescription, the clinician, the
patient's sessions up to this one and the metric and report versions; the fingerprint is a hash
of those, so a stored PDF is served while they are unchanged and made again (identically, from
the same data) when one changes, e.g. the patient's record is corrected.

:func:`session_report` and :func:`reports_for` *draw* missing PDFs, so the server calls them only
in its report workers (:mod:`app.reports.renderer`); :func:`stored_session_report` and
:func:`stored_sizes` only read.
"""

from __future__ import annotations

import hashlib
import json

from app.metrics import METRICS_VERSION
from app.reports.content import build_content
from app.reports.pdf import report_pdf
from app.reports.record import (SessionRecord, clinician_of, load_record, patient_records,
                                user_index)
from app.storage import reports as report_store
from app.storage import write_transaction

REPORT_VERSION = 1


def fingerprint(db, record: SessionRecord, history: list[SessionRecord],
                users: dict | None = None) -> str:
    parts = {"report": REPORT_VERSION, "metrics": METRICS_VERSION, "patient": record.patient,
             "session": record.session, "prescription": record.prescription["id"],
             "clinician": clinician_of(db, record.session, users),
             "history": [(r.id, r.session["status"], r.session["ended_at"]) for r in history]}
    text = json.dumps(parts, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def history_of(db, record: SessionRecord) -> list[SessionRecord]:
    return patient_records(db, record.patient["id"], up_to=record.id)


def make_report(db, record: SessionRecord, history: list[SessionRecord] | None = None) -> bytes:
    """The report PDF, made now (not stored)."""
    return report_pdf(build_content(db, record, history if history is not None
                                    else history_of(db, record)))


def session_report(db, sid: int) -> bytes:
    """The session's report PDF: the stored one while its inputs are unchanged, else made (and
    stored when the session has finished)."""
    record = load_record(db, sid)
    history = history_of(db, record)
    if not record.finished:
        return make_report(db, record, history)
    return reports_for(db, history, only={sid})[sid]


def fingerprints(db, history: list[SessionRecord], *,
                 only: set[int] | None = None) -> dict[int, str]:
    """{session id: report fingerprint} of the finished sessions of ``history`` (one patient's
    sessions in id order; those in ``only`` when given)."""
    users = user_index(db)
    return {r.id: fingerprint(db, r, history[:i + 1], users) for i, r in enumerate(history)
            if r.finished and (only is None or r.id in only)}


def stored_session_report(db, sid: int) -> bytes | None:
    """The session's stored PDF while its inputs are unchanged, else None (nothing is drawn)."""
    record = load_record(db, sid)
    if not record.finished:
        return None
    keys = fingerprints(db, history_of(db, record), only={sid})
    return report_store.stored_reports(db, keys).get(sid)


def stored_sizes(db, history: list[SessionRecord]) -> dict[int, int]:
    """{session id: size [bytes]} of the current stored PDFs of ``history``'s sessions."""
    return report_store.stored_report_sizes(db, fingerprints(db, history))


def reports_for(db, history: list[SessionRecord], *,
                only: set[int] | None = None) -> dict[int, bytes]:
    """{session id: report PDF} for the finished sessions of ``history`` (one patient's
    sessions in id order; those in ``only`` when given): stored ones read in one query,
    missing ones made and stored."""
    keys = fingerprints(db, history, only=only)
    pdfs = report_store.stored_reports(db, keys)
    made = {}
    for i, r in enumerate(history):
        if r.id in keys and r.id not in pdfs:
            made[r.id] = make_report(db, r, history[:i + 1])
    if made:
        with write_transaction(db):
            for sid, pdf in made.items():
                report_store.store_report(db, sid, keys[sid], pdf)
    return {**pdfs, **made}
