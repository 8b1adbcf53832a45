"""FHIR Bulk Data export (Bulk Data Access IG 2.0): the job, run in a process of its own.

The kick-off records a job (:mod:`app.storage.fhir_exports`) and starts :func:`run_export` in a
spawned process: the server's event loop and its GIL stay free for stops and reads while the
export reads every patient and writes one NDJSON file per resource type, a line per resource,
streamed to disk as it goes (never the whole population in memory). Progress ("7/20
patients") is stored after each patient; the manifest when done. DiagnosticReports reference
their PDFs (``Binary/{sid}-report`` under the job's base URL), so no PDF is drawn here. Files
are deleted, with the job, once ``expires_unix`` has passed (:func:`remove_expired`, called
on every export request).

``_since`` keeps the resources whose ``meta.lastUpdated`` is at or after it; Practitioner and
Device, whose changes are not recorded, are always included in a system-level export.
"""

from __future__ import annotations

import json
import logging
import shutil
import time
from pathlib import Path

from app.fhir.search import instant
from app.fhir.service import PATIENT_COMPARTMENT, PatientResources
from app.storage import Storage, write_transaction
from app.storage import fhir_exports as export_store
from app.storage import patients as patient_store

log = logging.getLogger(__name__)
LEVELS = ("system", "patient")
NDJSON = ".ndjson"


def file_name(resource_type: str) -> str:
    return resource_type + NDJSON


class _Writers:
    """One NDJSON file per resource type, opened on its first line."""

    def __init__(self, directory: Path):
        self.directory, self.files, self.counts = directory, {}, {}

    def write(self, resource: dict) -> None:
        resource_type = resource["resourceType"]
        if resource_type not in self.files:
            self.files[resource_type] = open(self.directory / file_name(resource_type), "w",
                                             encoding="utf-8")
            self.counts[resource_type] = 0
        self.files[resource_type].write(json.dumps(resource, ensure_ascii=False,
                                                   allow_nan=False, separators=(",", ":")))
        self.files[resource_type].write("\n")
        self.counts[resource_type] += 1

    def close(self) -> None:
        for handle in self.files.values():
            handle.close()


def _changed_since(resource: dict, since) -> bool:
    if since is None or resource["resourceType"] in ("Practitioner", "Device"):
        return True
    stamp = resource.get("meta", {}).get("lastUpdated")
    return stamp is None or instant(stamp) >= since


def run_export(db_path: str, job_id: str, directory: str, expiry_s: float) -> None:
    """The export process: write the job's files into ``directory``, then its manifest."""
    db = Storage(db_path).connect()
    try:
        job = export_store.get_export(db, job_id)
        try:
            output = _write_files(db, job, Path(directory))
        except Exception as exc:             # recorded for the status poll, then re-raised
            log.exception("FHIR export %s failed", job_id)
            with write_transaction(db):
                export_store.update_export(db, job_id, status="failed", error=str(exc),
                                           finished_unix=time.time(),
                                           expires_unix=time.time() + expiry_s)
            raise
        with write_transaction(db):
            export_store.update_export(db, job_id, status="completed", output=output,
                                       progress="done", finished_unix=time.time(),
                                       expires_unix=time.time() + expiry_s)
    finally:
        db.close()


def _write_files(db, job: dict, directory: Path) -> list[dict]:
    directory.mkdir(parents=True, exist_ok=True)
    types = set(job["types"])
    since = instant(job["since"]) if job["since"] else None
    shared: dict[str, dict[str, dict]] = {"Practitioner": {}, "Device": {}}
    writers = _Writers(directory)
    try:
        pids = patient_store.patient_ids(db)
        for done, pid in enumerate(pids, start=1):
            found = PatientResources(db, pid, base_url=job["base_url"])     # PDFs by reference
            for resource_type in PATIENT_COMPARTMENT:
                if resource_type in types:
                    for resource in found.by_type[resource_type]:
                        if _changed_since(resource, since):
                            writers.write(resource)
            for resource_type, seen in shared.items():
                seen.update((r["id"], r) for r in found.by_type[resource_type])
            with write_transaction(db):
                export_store.update_export(db, job["id"], progress=f"{done}/{len(pids)} "
                                                                   "patients")
        for resource_type, seen in shared.items():
            if resource_type in types:
                for rid in sorted(seen):
                    writers.write(seen[rid])
    finally:
        writers.close()
    return [{"type": t, "url": f"{job['base_url']}/bulk-files/{job['id']}/{file_name(t)}",
             "count": n} for t, n in writers.counts.items()]


def manifest(job: dict) -> dict:
    """The completed job's manifest (Bulk Data IG "Response - Complete Status")."""
    return {"transactionTime": job["transaction_time"], "request": job["request_url"],
            "requiresAccessToken": True, "output": job["output"] or [], "error": []}


def remove_expired(db, root: Path, now_unix: float) -> list[str]:
    """Delete the files and rows of every job past its expiry; the ids removed."""
    removed = []
    for job in export_store.expired_exports(db, now_unix):
        shutil.rmtree(root / job["id"], ignore_errors=True)
        with write_transaction(db):
            export_store.delete_export(db, job["id"])
        removed.append(job["id"])
    return removed
