"""Reports and FHIR: a session report PDF for a 20 s twin session, and ``$everything`` for a
patient with 100 sessions (targets from issue 9: <= 1.5 s and <= 500 ms).

A console is served from this process (``app.api.embedded``) with the controller on a fresh
database; one real ~20 s elbow-flexion session runs on the twin (fast mode), and for the
100-session patient its stored samples are copied into 99 more sessions of the same
prescription. The PDF is timed as made from the database (not the stored copy); ``$everything``
is timed over HTTP once the sessions' outcomes and reports are stored (the first call, which
computes and stores them, is reported too, without a target).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import httpx

from app.bench import Timing, best_of
from app.bench.clinician import seed_clinician, signed_in

TARGET_PDF_S = 1.5
TARGET_EVERYTHING_S = 0.5
ROM = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 0, "max_deg": 100}},
       "max_velocity_deg_s": 30, "max_acceleration_deg_s2": 60}


def run(*, quick: bool) -> list[Timing]:
    from app.api.embedded import serve_in_thread
    from app.api.settings import Settings
    sessions = 20 if quick else 100
    with tempfile.TemporaryDirectory(prefix="rehab-bench-reports-") as folder:
        settings = Settings(db_path=Path(folder) / "console.db", start_controller=True,
                            start_viewer=False)
        token, password = _token(settings)
        server = serve_in_thread(settings)
        try:
            if not server.app.state.sessions.ready.wait(60):
                raise RuntimeError("the controller process did not start")
            client = httpx.Client(base_url=server.url, timeout=600,
                                  headers={"Authorization": f"Bearer {token}"})
            clinician = signed_in(server.url, password, timeout_s=600)
            pid, sid, motion_s = _one_session(client, clinician)
            clinician.close()
            timings = [_pdf(settings, sid, motion_s)]
            _copies(settings, sid, sessions - 1)
            path = f"/fhir/Patient/{pid}/$everything"
            start = time.perf_counter()
            first = client.get(path)
            first.raise_for_status()
            timings.append(Timing("reports", f"$everything first call, {sessions} sessions", 1,
                                  "call", time.perf_counter() - start))
            per_call = best_of(lambda: client.get(path).raise_for_status(), repeat=5)
            timings.append(Timing("reports", f"$everything, {sessions} sessions "
                                  f"({len(first.content) / 1e6:.1f} MB)", 1, "call", per_call,
                                  None if quick else TARGET_EVERYTHING_S))
            client.close()
        finally:
            server.stop()
    return timings


def _token(settings) -> tuple[str, str]:
    """A console token (scopes write, fhir) and the bench clinician's password (only a person
    signed in may start motion)."""
    from app.api.passwords import new_bearer_token, secret_hash
    from app.storage import Storage
    from app.storage import users
    storage = Storage(settings.db_path)
    storage.migrate()
    token = new_bearer_token()
    db = storage.connect()
    users.create_token(db, name="bench", token_hash=secret_hash(token),
                       scopes=["write", "fhir"], created_by="bench")
    password = seed_clinician(db)
    db.commit()
    db.close()
    return token, password


def _one_session(client: httpx.Client, clinician: httpx.Client) -> tuple[int, int, float]:
    """A patient, a ~20 s elbow-flexion prescription and its session run to completed."""
    pid = client.post("/api/v1/patients", json={"mrn": "BENCH-1", "name": "Bench Patient",
                                                "side": "right", "mass_kg": 70}).json()["id"]
    client.put(f"/api/v1/patients/{pid}/rom", json=ROM).raise_for_status()
    plans = []
    for hold_s in (1, 2, 3, 4, 5, 6):      # the prescription whose plan is closest to 20 s
        reply = client.post(f"/api/v1/patients/{pid}/prescriptions", json={
            "robot": "exo6", "exercise": "elbow_flexion", "repetitions": 1, "hold_s": hold_s})
        reply.raise_for_status()
        plans.append(reply.json())
    rx = min(plans, key=lambda p: abs(p["planned_duration_s"] - 20.0))
    for _ in range(3):                 # a loaded machine can miss the console heartbeat: retry
        sid = clinician.post(f"/api/v1/prescriptions/{rx['id']}/sessions",
                          json={"driver": "twin", "realtime": False}).json()["id"]
        session = _finished(client, sid)
        if session["status"] == "completed":
            break
        clinician.post("/api/v1/controller/resume")      # a supervisor stop latches until then
    else:
        raise RuntimeError(f"the bench session ended {session['status']}: "
                           f"{session['stop_reason']}")
    return pid, sid, rx["planned_duration_s"]


def _finished(client: httpx.Client, sid: int) -> dict:
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        session = client.get(f"/api/v1/sessions/{sid}").json()
        if session["status"] not in ("pending", "running"):
            return session
        time.sleep(0.1)
    raise RuntimeError(f"the bench session {sid} did not finish")


def _pdf(settings, sid: int, motion_s: float) -> Timing:
    from app.reports import load_record, make_report
    from app.storage import Storage
    db = Storage(settings.db_path).connect()
    record = load_record(db, sid)
    per_pdf = best_of(lambda: make_report(db, record), repeat=3)
    db.close()
    return Timing("reports", f"session report PDF, {motion_s:.0f} s session", 1, "report",
                  per_pdf, TARGET_PDF_S)


def _copies(settings, sid: int, count: int) -> None:
    """``count`` more finished sessions of the same prescription with the same samples."""
    from app.storage import Storage, write_transaction
    from app.storage import sessions as store
    db = Storage(settings.db_path).connect()
    original = store.require_session(db, sid)
    rows = [(r["k"], r["t_s"], r["phase"], r["q"], r["q_cmd"], r["qd"], r["qd_cmd"],
             r["tau_motor"], r["tau_interaction"]) for r in store.iter_samples(db, sid)]
    for _ in range(count):
        with write_transaction(db):
            copy = store.create_session(db, prescription_id=original["prescription_id"],
                                        patient_id=original["patient_id"], driver="twin",
                                        realtime=False, created_by=original["created_by"])
            store.update_session(db, copy["id"], status="completed",
                                 started_at=original["started_at"],
                                 ended_at=original["ended_at"], metrics=original["metrics"],
                                 dry_run=original["dry_run"])
            store.append_samples(db, copy["id"], rows)
    db.close()
