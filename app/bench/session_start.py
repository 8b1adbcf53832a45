"""Session start latency by prescription length: ``POST …/sessions`` to ``running`` on the
console's real server, controller process and rehearsal process (elbow lift on exo6, real-time
twin, 20 s, 5 min and 30 min, after one untimed warm-up start), with the parts that make it up
(the request: plan, check by segment extremes, send; the rehearsal building its lead) and the
real-time loop's pacing over 2 s while the rehearsal runs ahead of it."""

from __future__ import annotations

import contextlib
import tempfile
import time
import uuid
from pathlib import Path

from app.bench import Timing
from app.bench.clinician import seed_clinician, signed_in

LENGTHS = {"20 s": 1, "5 min": 15, "30 min": 90}     # elbow lift repetitions of 20 s


def run(*, quick: bool) -> list[Timing]:
    from app.api.embedded import serve_in_thread
    from app.api.settings import Settings
    from app.storage import Storage

    lengths = {"20 s": 1, "30 min": 90} if quick else LENGTHS
    timings: list[Timing] = []
    with tempfile.TemporaryDirectory() as tmp:
        settings = Settings(db_path=Path(tmp) / "console.db", start_controller=True,
                            start_viewer=False)
        storage = Storage(settings.db_path)
        storage.migrate()
        db = storage.connect()
        password = seed_clinician(db)
        db.close()
        server = serve_in_thread(settings)
        try:
            assert server.app.state.sessions.ready.wait(60), "no controller process"
            with contextlib.closing(signed_in(server.url, password, timeout_s=60)) as client:
                pid = client.post("/api/v1/patients", json={
                    "mrn": f"BENCH-{uuid.uuid4().hex[:8]}", "name": "Bench",
                    "side": "right"}).json()["id"]
                client.put(f"/api/v1/patients/{pid}/rom", json={"robot": "exo6", "joints": {}})
                _start(client, pid, "warm-up", 1)     # the server's first request pays imports
                for label, repetitions in lengths.items():
                    timings += _start(client, pid, label, repetitions)
        finally:
            server.stop()
    return timings


def _start(client, pid: int, label: str, repetitions: int) -> list[Timing]:
    rx = client.post(f"/api/v1/patients/{pid}/prescriptions", json={
        "robot": "exo6", "exercise": "elbow_lift", "repetitions": repetitions}).json()["id"]
    start = time.perf_counter()
    reply = client.post(f"/api/v1/prescriptions/{rx}/sessions",
                        json={"driver": "twin", "realtime": True})
    answered = time.perf_counter() - start
    reply.raise_for_status()
    sid = reply.json()["id"]
    while client.get(f"/api/v1/sessions/{sid}").json()["status"] == "pending":
        if time.perf_counter() - start > 120:
            raise RuntimeError(f"the {label} session did not start")
        time.sleep(0.005)
    running = time.perf_counter() - start
    time.sleep(2.0)                      # the real-time loop with the rehearsal running ahead
    client.post(f"/api/v1/sessions/{sid}/stop", json={"reason": "bench"}).raise_for_status()
    deadline = time.monotonic() + 30
    while (session := client.get(f"/api/v1/sessions/{sid}").json())["status"] == "running":
        if time.monotonic() > deadline:
            raise RuntimeError(f"the {label} session did not stop")
        time.sleep(0.05)
    metrics = session.get("metrics") or {}
    ahead = metrics.get("rehearsal_ahead") or {}
    pacing = metrics.get("pacing") or {}
    rows = [Timing("sessions", f"{label} session: POST -> running", 1, "start", running, 1.5),
            Timing("sessions", f"{label} session: POST answered (plan, check, send)", 1,
                   "request", answered),
            Timing("sessions", f"{label} session: rehearsal lead built", 1, "start",
                   (ahead.get("lead_after_ms") or float("nan")) / 1e3)]
    if pacing:
        rows.append(Timing("sessions", f"{label} session: rt period error p99, rehearsal "
                           "ahead", pacing["periods"], "period",
                           pacing["period_error_p99_ms"] / 1e3, 1e-3))
    return rows
