"""Sessions, their recorded samples and safety events: what the session runtime writes.

Samples are SI: q, q_cmd [rad], qd, qd_cmd [rad/s], tau_motor, tau_interaction [N·m], each a JSON
array in joint order. :func:`append_samples` commits one batch in one transaction: a batch is
either wholly stored or not at all.
"""

from __future__ import annotations

import json
from typing import Iterable, Iterator

from app.exceptions import InvalidInput
from app.storage.database import NotFound, utc_now
from app.storage.records import encode_json, fetch_all, fetch_one, finite_or_none, insert, update

STATUSES = ("pending", "running", "completed", "stopped", "aborted", "interrupted")
FINAL_STATUSES = ("completed", "stopped", "aborted", "interrupted")
SAMPLE_COLUMNS = ("k", "t_s", "phase", "q", "q_cmd", "qd", "qd_cmd", "tau_motor",
                  "tau_interaction")
_JSON = ("metrics", "dry_run")
_COLUMNS = ("id, prescription_id, patient_id, driver, realtime, status, stop_reason, started_at, "
            "ended_at, metrics, dry_run, created_by, created_at")
_UPDATABLE = {"status", "stop_reason", "started_at", "ended_at", "metrics", "dry_run", "driver",
              "realtime"}
_EVENT_FIELDS = ("t_s", "kind", "joint", "value", "limit_value", "message")


def _session(row: dict | None) -> dict | None:
    if row is not None:
        row["realtime"] = bool(row["realtime"])
    return row


def create_session(db, *, prescription_id: int, patient_id: int, driver: str, realtime: bool,
                   created_by: str, metrics: dict | None = None) -> dict:
    """A new session, status ``pending``; ``metrics``: what is known before it runs (the arm
    model it is sized with), kept when the run's metrics arrive."""
    sid = insert(db, "sessions", {"prescription_id": prescription_id, "patient_id": patient_id,
                                  "driver": driver, "realtime": int(bool(realtime)),
                                  "status": "pending", "created_by": created_by,
                                  "created_at": utc_now(),
                                  "metrics": encode_json(metrics)})
    return get_session(db, sid)


def get_session(db, sid: int) -> dict | None:
    return _session(fetch_one(db, f"SELECT {_COLUMNS} FROM sessions WHERE id = ?", (sid,),
                              _JSON))


def require_session(db, sid: int) -> dict:
    session = get_session(db, sid)
    if session is None:
        raise NotFound("session", sid)
    return session


def update_session(db, sid: int, **fields) -> None:
    """Set ``status``, ``stop_reason``, ``started_at``, ``ended_at``, ``metrics``, ``dry_run``
    (objects, or JSON text), ``driver``, ``realtime``."""
    unknown = set(fields) - _UPDATABLE
    if unknown:
        raise InvalidInput("session", sorted(unknown)[0], ", ".join(sorted(_UPDATABLE)))
    if "status" in fields and fields["status"] not in STATUSES:
        raise InvalidInput("status", fields["status"], "one of " + ", ".join(STATUSES))
    for column in _JSON:
        if column in fields:
            fields[column] = encode_json(fields[column])
    if "realtime" in fields:
        fields["realtime"] = int(bool(fields["realtime"]))
    if db.execute("SELECT 1 FROM sessions WHERE id = ?", (sid,)).fetchone() is None:
        raise NotFound("session", sid)
    update(db, "sessions", sid, fields)


def list_sessions(db, *, patient_id: int | None = None) -> list[dict]:
    """Sessions, newest first (of one patient when given)."""
    where, params = ("WHERE patient_id = ?", (patient_id,)) if patient_id is not None else ("", ())
    return [_session(r) for r in fetch_all(db, f"SELECT {_COLUMNS} FROM sessions {where} "
                                               "ORDER BY id DESC", params, _JSON)]


def interrupt_running(db, *, reason: str = "the console stopped while the session was "
                                          "running") -> list[int]:
    """Sessions left ``running`` or ``pending`` (at start-up: by a crash; or by a controller
    process that died) become ``interrupted`` with ``reason``; returns their ids."""
    with db.atomic():
        ids = [r[0] for r in db.execute("SELECT id FROM sessions WHERE status IN "
                                        "('running', 'pending') ORDER BY id").fetchall()]
        if ids:
            db.execute("UPDATE sessions SET status = 'interrupted', ended_at = coalesce("
                       "ended_at, ?), stop_reason = coalesce(stop_reason, ?) "
                       "WHERE status IN ('running', 'pending')", (utc_now(), reason))
    return ids


def append_samples(db, sid: int, rows: Iterable[tuple]) -> int:
    """Store rows ``(k, t_s, phase, q, q_cmd, qd, qd_cmd, tau_motor, tau_interaction)`` (arrays
    as lists) in one transaction; returns how many. A non-finite value is stored as null."""
    encoded = [(sid, int(k), float(t_s), str(phase),
                *(json.dumps([finite_or_none(v) for v in array]) for array in arrays))
               for k, t_s, phase, *arrays in rows]
    if not encoded:
        return 0
    with db.atomic():
        db.conn.executemany(f"INSERT INTO samples (session_id, {', '.join(SAMPLE_COLUMNS)}) "
                            "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", encoded)
    return len(encoded)


def iter_samples(db, sid: int, *, batch: int = 2000) -> Iterator[dict]:
    """The session's samples in k order, arrays decoded (SI units)."""
    last = -1
    while True:
        rows = db.execute(f"SELECT {', '.join(SAMPLE_COLUMNS)} FROM samples WHERE session_id = ? "
                          "AND k > ? ORDER BY k LIMIT ?", (sid, last, batch)).fetchall()
        for row in rows:
            sample = dict(zip(SAMPLE_COLUMNS, row))
            for column in SAMPLE_COLUMNS[3:]:
                sample[column] = json.loads(sample[column])
            yield sample
        if len(rows) < batch:
            return
        last = rows[-1][0]


def count_samples(db, sid: int) -> int:
    return db.execute("SELECT count(*) FROM samples WHERE session_id = ?", (sid,)).fetchone()[0]


def add_safety_event(db, sid: int, event: dict) -> int:
    """Store a supervisor event ``{t_s, kind, joint, value, limit_value, message}``."""
    if "kind" not in event:
        raise InvalidInput("event.kind", None, "the kind of safety event")
    row = {name: event.get(name) for name in _EVENT_FIELDS}
    for name in ("t_s", "value", "limit_value"):
        row[name] = finite_or_none(row[name])
    row["message"] = str(row["message"] or "")
    return insert(db, "safety_events", {"session_id": sid, **row})


def safety_events(db, sid: int) -> list[dict]:
    return fetch_all(db, f"SELECT id, {', '.join(_EVENT_FIELDS)} FROM safety_events "
                         "WHERE session_id = ? ORDER BY id", (sid,))
