"""The append-only audit log: one row per state-changing request.

Who (principal kind, name, role), when, what (action, method, path), which patient, and the
record before and after. SQLite triggers abort any UPDATE or DELETE of a row. Secrets never enter
it: fields named like passwords, hashes, tokens, cookies or CSRF values are dropped from
``before`` and ``after``, at any depth.
"""

from __future__ import annotations

from app.storage.database import utc_now
from app.storage.records import encode_json, fetch_all, insert

SECRET_MARKERS = ("password", "token", "hash", "cookie", "csrf", "secret")


def without_secrets(value: object) -> object:
    """A copy of ``value`` with every secret-like key removed."""
    if isinstance(value, dict):
        return {k: without_secrets(v) for k, v in value.items()
                if not any(marker in str(k).lower() for marker in SECRET_MARKERS)}
    if isinstance(value, (list, tuple)):
        return [without_secrets(v) for v in value]
    return value


def record_audit(db, *, principal, action: str, method: str, path: str,
                 patient_id: int | None = None, before: object = None,
                 after: object = None, station: str | None = None) -> int:
    """Append one audit row; ``principal`` has ``kind``, ``name`` and ``role`` (a
    :class:`app.api.security.Principal`, or None for the console itself); ``station``: the
    station whose console made the change."""
    kind = getattr(principal, "kind", "system")
    name = getattr(principal, "name", "console")
    return insert(db, "audit_log", {
        "at": utc_now(), "principal_kind": kind, "principal_name": name,
        "role": getattr(principal, "role", None), "action": action, "method": method,
        "path": path, "patient_id": patient_id,
        "before": encode_json(without_secrets(before)),
        "after": encode_json(without_secrets(after)), "station": station})


def list_audit(db, *, patient_id: int | None = None, limit: int = 100,
               offset: int = 0) -> list[dict]:
    """Audit rows, newest first (of one patient when given)."""
    where, params = ("WHERE patient_id = ?", (patient_id,)) if patient_id is not None else ("", ())
    return fetch_all(db, f"SELECT * FROM audit_log {where} ORDER BY id DESC LIMIT ? OFFSET ?",
                     (*params, limit, offset), ("before", "after"))
