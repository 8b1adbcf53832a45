"""Bulk Data export jobs: what was asked, by whom, how far it got and where its files are."""

from __future__ import annotations

import json

from app.storage.records import fetch_all, fetch_one, insert, update_by

_JSON = ("types", "output")
_COLUMNS = ("id, level, types, since, request_url, base_url, owner, status, progress, "
            "transaction_time, output, error, finished_unix, expires_unix")
_UPDATABLE = {"status", "progress", "output", "error", "finished_unix", "expires_unix"}


def create_export(db, *, job_id: str, level: str, types: list[str], since: str | None,
                  request_url: str, base_url: str, owner: str, transaction_time: str) -> dict:
    insert(db, "fhir_exports", {"id": job_id, "level": level, "types": json.dumps(types),
                                "since": since, "request_url": request_url,
                                "base_url": base_url, "owner": owner, "status": "in-progress",
                                "transaction_time": transaction_time})
    return get_export(db, job_id)


def get_export(db, job_id: str) -> dict | None:
    return fetch_one(db, f"SELECT {_COLUMNS} FROM fhir_exports WHERE id = ?", (job_id,), _JSON)


def update_export(db, job_id: str, **fields) -> None:
    unknown = set(fields) - _UPDATABLE
    if unknown:
        raise ValueError(f"fhir_exports: cannot set {sorted(unknown)}")
    if "output" in fields:
        fields["output"] = json.dumps(fields["output"])
    update_by(db, "fhir_exports", "id", job_id, fields)


def expired_exports(db, now_unix: float) -> list[dict]:
    return fetch_all(db, f"SELECT {_COLUMNS} FROM fhir_exports WHERE expires_unix < ?",
                     (now_unix,), _JSON)


def delete_export(db, job_id: str) -> None:
    db.execute("DELETE FROM fhir_exports WHERE id = ?", (job_id,))
