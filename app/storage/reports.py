"""What is derived from finished sessions (outcome metrics, report PDFs) and FHIR push records.

Outcomes and reports are caches of pure functions of stored data: a row is valid while its
``version`` (metrics) or ``fingerprint`` (report) matches what the caller would compute now.
Push records are append-only.
"""

from __future__ import annotations

import hashlib
import json

from app.storage.database import utc_now
from app.storage.records import encode_json, fetch_all, fetch_one, insert

_PUSH_COLUMNS = ("id, session_id, url, status, attempts, response_status, response_body, "
                 "created_by, created_at, finished_at")


def _save_by_session(db, table: str, row: dict) -> None:
    """Insert the session's row of ``table``, or replace what it holds (either engine)."""
    columns = ", ".join(row)
    changes = ", ".join(f"{name} = excluded.{name}" for name in row if name != "session_id")
    db.execute(f"INSERT INTO {table} ({columns}) VALUES ({', '.join('?' for _ in row)}) "
               f"ON CONFLICT (session_id) DO UPDATE SET {changes}", tuple(row.values()))


def stored_outcomes(db, session_ids: list[int], version: int) -> dict[int, dict]:
    """{session id: metrics} of the given sessions whose stored outcome has ``version``."""
    if not session_ids:
        return {}
    marks = ", ".join("?" for _ in session_ids)
    rows = db.execute(f"SELECT session_id, metrics FROM session_outcomes WHERE version = ? "
                      f"AND session_id IN ({marks})", (version, *session_ids)).fetchall()
    return {sid: json.loads(metrics) for sid, metrics in rows}


def store_outcome(db, session_id: int, version: int, metrics: dict) -> None:
    _save_by_session(db, "session_outcomes", {"session_id": session_id, "version": version,
                                              "metrics": encode_json(metrics),
                                              "computed_at": utc_now()})


def stored_report(db, session_id: int, fingerprint: str) -> bytes | None:
    """The stored PDF of the session if it was made from ``fingerprint``."""
    row = db.execute("SELECT pdf FROM session_reports WHERE session_id = ? AND fingerprint = ?",
                     (session_id, fingerprint)).fetchone()
    return None if row is None else bytes(row[0])


def stored_reports(db, fingerprints: dict[int, str]) -> dict[int, bytes]:
    """{session id: PDF} of those sessions whose stored report matches its fingerprint."""
    if not fingerprints:
        return {}
    marks = ", ".join("?" for _ in fingerprints)
    rows = db.execute(f"SELECT session_id, fingerprint, pdf FROM session_reports WHERE "
                      f"session_id IN ({marks})", tuple(fingerprints)).fetchall()
    return {sid: bytes(pdf) for sid, fingerprint, pdf in rows if fingerprints[sid] == fingerprint}


def stored_report_sizes(db, fingerprints: dict[int, str]) -> dict[int, int]:
    """{session id: PDF size [bytes]} of those sessions whose stored report matches its
    fingerprint, without reading the PDFs."""
    if not fingerprints:
        return {}
    marks = ", ".join("?" for _ in fingerprints)
    rows = db.execute(f"SELECT session_id, fingerprint, length(pdf) FROM session_reports WHERE "
                      f"session_id IN ({marks})", tuple(fingerprints)).fetchall()
    return {sid: size for sid, fingerprint, size in rows if fingerprints[sid] == fingerprint}


def store_report(db, session_id: int, fingerprint: str, pdf: bytes) -> None:
    _save_by_session(db, "session_reports", {
        "session_id": session_id, "fingerprint": fingerprint, "pdf": pdf,
        "sha256": hashlib.sha256(pdf).hexdigest(), "generated_at": utc_now()})


def add_push(db, *, session_id: int, url: str, bundle: dict, status: str, attempts: list[dict],
             response_status: int | None, response_body: str | None, created_by: str,
             created_at: str) -> dict:
    """Record one push (after its last attempt)."""
    pid = insert(db, "fhir_pushes", {
        "session_id": session_id, "url": url, "bundle": encode_json(bundle), "status": status,
        "attempts": encode_json(attempts), "response_status": response_status,
        "response_body": response_body, "created_by": created_by, "created_at": created_at,
        "finished_at": utc_now()})
    return get_push(db, pid)


def get_push(db, push_id: int, *, with_bundle: bool = False) -> dict | None:
    columns = _PUSH_COLUMNS + (", bundle" if with_bundle else "")
    return fetch_one(db, f"SELECT {columns} FROM fhir_pushes WHERE id = ?", (push_id,),
                     ("attempts", "bundle"))


def list_pushes(db, session_id: int) -> list[dict]:
    """The session's push records, newest first (without the bundles)."""
    return fetch_all(db, f"SELECT {_PUSH_COLUMNS} FROM fhir_pushes WHERE session_id = ? "
                         "ORDER BY id DESC", (session_id,), ("attempts",))
