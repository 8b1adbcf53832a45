"""Push a finished session to a hospital's FHIR server: a transaction Bundle, POSTed to the
server's base URL, retried with exponential back-off, and recorded (what was sent, every attempt,
the answer) in ``fhir_pushes``.

Retried: connection failures and time-outs, 408, 429 and 5xx answers (a ``Retry-After`` of a few
seconds is honoured). Not retried: other 4xx answers (the server refused the content).
"""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request
from collections.abc import Callable

from app.exceptions import InvalidInput
from app.fhir.bundles import transaction
from app.fhir.service import PatientResources
from app.reports.record import FINISHED
from app.reports.service import session_report
from app.storage import reports as report_store
from app.storage import sessions as session_store
from app.storage import utc_now, write_transaction

RETRY_STATUSES = frozenset({408, 429, 500, 502, 503, 504})
MAX_WAIT_S = 30.0
MAX_BODY_CHARS = 65536


def session_resources(db, sid: int, pdf_of: Callable[[int], bytes] | None = None) -> list[dict]:
    """The resources a push of session ``sid`` carries: its patient, prescription, procedure,
    observations and report (its PDF inline: the receiver may not reach this console), and the
    practitioners and device they reference. ``pdf_of(sid)`` gives the PDF (the server's report
    workers); without it the PDF is read or drawn here."""
    session = session_store.require_session(db, sid)
    if session["status"] not in FINISHED:
        raise InvalidInput("session", f"{sid} ({session['status']})",
                           "a finished session: " + ", ".join(FINISHED))
    pdf = pdf_of(sid) if pdf_of is not None else session_report(db, sid)
    everything = PatientResources(db, session["patient_id"], base_url=None, inline={sid: pdf})
    procedure = f"Procedure/{sid}"
    chosen = [r for r in everything.everything() if
              (r["resourceType"] == "ServiceRequest" and r["id"] == str(session["prescription_id"]))
              or (r["resourceType"] in ("Procedure", "DiagnosticReport") and r["id"] == str(sid))
              or (r["resourceType"] == "Observation"
                  and r["partOf"][0]["reference"] == procedure)
              or r["resourceType"] == "Patient"]
    text = json.dumps(chosen)
    chosen += [r for r in everything.by_type["Practitioner"] + everything.by_type["Device"]
               if f'"{r["resourceType"]}/{r["id"]}"' in text]
    return chosen


def post_with_retries(url: str, body: bytes, *, attempts: int, backoff_s: float,
                      timeout_s: float, sleep: Callable[[float], None] = time.sleep
                      ) -> tuple[list[dict], int | None, str | None]:
    """POST ``body`` until an answer that is not retried, at most ``attempts`` times; returns
    (the attempts, the last HTTP status or None, the last answer's body)."""
    log, status, text = [], None, None
    for n in range(1, attempts + 1):
        started, error, retry_after = time.monotonic(), None, None
        request = urllib.request.Request(url, data=body, method="POST", headers={
            "Content-Type": "application/fhir+json", "Accept": "application/fhir+json"})
        try:
            with urllib.request.urlopen(request, timeout=timeout_s) as reply:
                status, text = reply.status, reply.read().decode("utf-8", "replace")
        except urllib.error.HTTPError as exc:
            status, text = exc.code, exc.read().decode("utf-8", "replace")
            retry_after = exc.headers.get("Retry-After")
        except (urllib.error.URLError, TimeoutError, OSError) as exc:
            status, text, error = None, None, str(getattr(exc, "reason", exc))
        entry = {"attempt": n, "at": utc_now(), "status": status, "error": error,
                 "elapsed_ms": round((time.monotonic() - started) * 1e3, 1)}
        log.append(entry)
        if status is not None and status < 300:
            break
        if status is not None and status not in RETRY_STATUSES:
            break
        if n < attempts:
            wait = min(backoff_s * 2 ** (n - 1), MAX_WAIT_S)
            if retry_after and retry_after.strip().isdigit():
                wait = min(max(wait, float(retry_after)), MAX_WAIT_S)
            entry["wait_s"] = wait
            sleep(wait)
    return log, status, None if text is None else text[:MAX_BODY_CHARS]


def push_session(db, sid: int, *, url: str, created_by: str, attempts: int = 4,
                 backoff_s: float = 0.5, timeout_s: float = 10.0,
                 pdf_of: Callable[[int], bytes] | None = None) -> dict:
    """Push session ``sid`` to the FHIR server at ``url`` (its base) and store the record."""
    if not attempts >= 1:
        raise InvalidInput("attempts", attempts, "at least 1")
    bundle = transaction(session_resources(db, sid, pdf_of))
    created_at = utc_now()
    log, status, text = post_with_retries(url, json.dumps(bundle).encode("utf-8"),
                                          attempts=attempts, backoff_s=backoff_s,
                                          timeout_s=timeout_s)
    delivered = status is not None and 200 <= status < 300
    with write_transaction(db):
        return report_store.add_push(db, session_id=sid, url=url, bundle=bundle,
                                     status="delivered" if delivered else "failed",
                                     attempts=log, response_status=status, response_body=text,
                                     created_by=created_by, created_at=created_at)


class PushOnFinish:
    """Pushes every session that finishes to ``settings.fhir_push_url``, one at a time, in a
    background thread (the retries wait), with its record in ``fhir_pushes`` and a row in the
    audit log by the console itself. ``pdf_of`` (set by the console: its report workers) gives
    the report PDFs, so none is drawn in the server's process."""

    def __init__(self, storage, settings, pdf_of: Callable[[int], bytes] | None = None):
        from concurrent.futures import ThreadPoolExecutor
        self.storage, self.settings, self.pdf_of = storage, settings, pdf_of
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="fhir-push")

    def submit(self, sid: int):
        """Queue session ``sid`` (finished) for a push; returns the future of its record."""
        return self._pool.submit(self._push, sid)

    def close(self) -> None:
        """Let the push in flight finish; drop those not started (each can be pushed again with
        ``POST /api/v1/sessions/{sid}/fhir-push``)."""
        self._pool.shutdown(wait=True, cancel_futures=True)

    def _push(self, sid: int) -> dict:
        from app.storage.audit import record_audit
        s, db = self.settings, self.storage.connect()
        try:
            record = push_session(db, sid, url=s.fhir_push_url, created_by="console (on finish)",
                                  attempts=s.fhir_push_attempts, backoff_s=s.fhir_push_backoff_s,
                                  timeout_s=s.fhir_push_timeout_s, pdf_of=self.pdf_of)
            patient_id = session_store.require_session(db, sid)["patient_id"]
            with write_transaction(db):
                record_audit(db, principal=None, action="session.fhir_push", method="AUTO",
                             path=f"session {sid} finished", patient_id=patient_id,
                             after={"push": record["id"], "status": record["status"],
                                    "url": s.fhir_push_url}, station=s.station)
            return record
        finally:
            db.close()
