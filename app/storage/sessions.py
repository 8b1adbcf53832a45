"""Sessions and their safety events: what the session runtime writes. The samples are in
:mod:`app.storage.samples` (binary blocks); its row functions are re-exported here."""

from __future__ import annotations

from app.exceptions import InvalidInput
from app.storage.database import NotFound, utc_now, write_transaction
from app.storage.records import encode_json, fetch_all, fetch_one, finite_or_none, insert, update
from app.storage.samples import append_samples, count_samples, iter_samples  # noqa: F401

STATUSES = ("pending", "running", "completed", "stopped", "aborted", "interrupted")
FINAL_STATUSES = ("completed", "stopped", "aborted", "interrupted")
_JSON = ("metrics", "dry_run")
_COLUMNS = ("id, prescription_id, patient_id, driver, realtime, status, stop_reason, started_at, "
            "ended_at, metrics, dry_run, created_by, created_at, station")
_UPDATABLE = {"status", "stop_reason", "started_at", "ended_at", "metrics", "dry_run", "driver",
              "realtime"}
_EVENT_FIELDS = ("t_s", "kind", "joint", "value", "limit_value", "message")


def _session(row: dict | None) -> dict | None:
    if row is not None:
        row["realtime"] = bool(row["realtime"])
    return row


def create_session(db, *, prescription_id: int, patient_id: int, driver: str, realtime: bool,
                   created_by: str, metrics: dict | None = None,
                   station: str | None = None) -> dict:
    """A new session, status ``pending``, run at ``station``; ``metrics``: what is known before
    it runs (the arm model it is sized with), kept when the run's metrics arrive."""
    sid = insert(db, "sessions", {"prescription_id": prescription_id, "patient_id": patient_id,
                                  "driver": driver, "realtime": int(bool(realtime)),
                                  "status": "pending", "created_by": created_by,
                                  "created_at": utc_now(),
                                  "metrics": encode_json(metrics), "station": station})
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


def interrupt_running(db, *, station: str | None, reason: str = "the console stopped while "
                                                               "the session was running"
                      ) -> list[int]:
    """This station's sessions left ``running`` or ``pending`` (at start-up: by a crash; or by
    a controller process that died) become ``interrupted`` with ``reason``; returns their ids.
    Sessions of other stations sharing the database are theirs to recover; those recorded
    before stations (station NULL) belonged to the one console of the file, taken as this one."""
    mine = "status IN ('running', 'pending') AND (station = ? OR station IS NULL)"
    with write_transaction(db):
        ids = [r[0] for r in db.execute(f"SELECT id FROM sessions WHERE {mine} ORDER BY id",
                                        (station,)).fetchall()]
        if ids:
            db.execute("UPDATE sessions SET status = 'interrupted', ended_at = coalesce("
                       f"ended_at, ?), stop_reason = coalesce(stop_reason, ?) WHERE {mine}",
                       (utc_now(), reason, station))
    return ids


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
