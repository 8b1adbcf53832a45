"""Reports and FHIR (issue 16 item 3): the session report PDF of a 20 s twin session (in this
process, and through the report workers), ``$everything`` cold for a patient with 20 (quick) or
100 sessions (targets 1 s and 2 s) and warm, and the event loop's lag p99 while reports draw:
in the report workers (as served) against in a thread of the server's process (as before).

A console is served from this process (``app.api.embedded``) with the controller on a fresh
database; one real ~20 s elbow-flexion session runs on the twin (fast mode), and its stored
samples and outcome metrics are copied into more sessions of the same prescription. "Cold": a
server that has not served them, no report drawn, the outcomes stored (the report workers store
them at each session's end); "no outcomes stored" also drops those (a database from before the
workers: every session's samples are decoded in the request). The lag is how late a 10 ms
``asyncio.sleep`` on the server's own loop wakes, sampled throughout.
"""

from __future__ import annotations

import asyncio
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import numpy as np

from app.bench import Timing, best_of
from app.bench.clinician import bench_token, seed_clinician, signed_in

TARGET_PDF_S = 1.5
TARGET_COLD_S = {20: 1.0, 100: 2.0}
TARGET_LAG_P99_S = 0.05          # our choice: a stop pressed meanwhile is answered at once
ROM = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 0, "max_deg": 100}},
       "max_velocity_deg_s": 30, "max_acceleration_deg_s2": 60}
PROBE_PERIOD_S = 0.01


def run(*, quick: bool) -> list[Timing]:
    from app.api.embedded import serve_in_thread
    from app.api.settings import Settings
    sessions, drawn = (20, 2) if quick else (100, 4)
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
            _wait_stored(settings, sid)                # drawn at its end, with no request
            timings = [_pdf(settings, sid, motion_s)]
            copies = _copies(settings, sid, sessions - 1)
            timings += _everything(client, settings, pid, sessions)
            loop = server.server.servers[0].get_loop()
            timings += _lag(client, settings, loop, copies[:drawn], copies[drawn:2 * drawn])
            client.close()
        finally:
            server.stop()
    return timings


def _everything(client: httpx.Client, settings, pid: int, sessions: int) -> list[Timing]:
    path = f"/fhir/Patient/{pid}/$everything"
    start = time.perf_counter()
    first = client.get(path)
    first.raise_for_status()
    cold = time.perf_counter() - start
    warm = best_of(lambda: client.get(path).raise_for_status(), repeat=5)
    size_mb = len(first.content) / 1e6
    rows = [Timing("reports", f"$everything cold, {sessions} sessions, no report drawn "
                   f"({size_mb:.1f} MB)", 1, "call", cold, TARGET_COLD_S.get(sessions)),
            Timing("reports", f"$everything warm, {sessions} sessions", 1, "call", warm)]
    from app.storage import Storage
    db = Storage(settings.db_path).connect()
    with db.conn:
        db.execute("DELETE FROM session_outcomes")
    db.close()
    start = time.perf_counter()
    client.get(path).raise_for_status()
    rows.append(Timing("reports", f"$everything, {sessions} sessions, no outcomes stored "
                       "either (samples decoded in the request)", 1, "call",
                       time.perf_counter() - start))
    return rows


def _lag(client: httpx.Client, settings, loop, by_workers: list[int],
         in_thread: list[int]) -> list[Timing]:
    """The loop's lag p99 idle, while the report workers draw ``by_workers`` (asked for over
    HTTP at once), and while ``in_thread`` are drawn in a thread of this (the server's)
    process, as report routes did before."""
    idle = _probe(loop, lambda: time.sleep(1.0))

    def ask_all():
        with ThreadPoolExecutor(len(by_workers)) as pool:
            list(pool.map(lambda s: client.get(f"/api/v1/sessions/{s}/report.pdf")
                          .raise_for_status(), by_workers))

    start = time.perf_counter()
    workers = _probe(loop, ask_all)
    per_pdf = (time.perf_counter() - start) / len(by_workers)

    def draw_in_thread():
        from app.reports.service import session_report
        from app.storage import Storage

        def draw(sid):
            db = Storage(settings.db_path).connect()
            session_report(db, sid)
            db.close()
        threads = [threading.Thread(target=draw, args=(s,)) for s in in_thread]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()

    threaded = _probe(loop, draw_in_thread)
    n = len(by_workers)
    return [Timing("reports", f"session report PDF through the report workers, {n} asked at "
                   "once (wall time per PDF)", n, "report", per_pdf),
            Timing("reports", "event-loop lag p99, idle", len(idle), "sample",
                   float(np.percentile(idle, 99))),
            Timing("reports", f"event-loop lag p99 while {n} reports draw in the report "
                   f"workers (max {max(workers) * 1e3:.0f} ms)", len(workers), "sample",
                   float(np.percentile(workers, 99)), TARGET_LAG_P99_S),
            Timing("reports", f"event-loop lag p99 while {n} reports draw in server threads "
                   f"(as before; max {max(threaded) * 1e3:.0f} ms)", len(threaded), "sample",
                   float(np.percentile(threaded, 99)))]


def _probe(loop, work) -> list[float]:
    """How late [s] each 10 ms sleep on ``loop`` woke while ``work()`` ran here."""
    done = threading.Event()

    async def sample() -> list[float]:
        lags = []
        while not done.is_set():
            start = loop.time()
            await asyncio.sleep(PROBE_PERIOD_S)
            lags.append(max(0.0, loop.time() - start - PROBE_PERIOD_S))
        return lags

    future = asyncio.run_coroutine_threadsafe(sample(), loop)
    try:
        work()
    finally:
        done.set()
    return future.result(30) or [0.0]


def _wait_stored(settings, sid: int, timeout_s: float = 120) -> None:
    from app.storage import Storage
    db = Storage(settings.db_path).connect()
    try:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if db.execute("SELECT 1 FROM session_reports WHERE session_id = ?",
                          (sid,)).fetchone():
                return
            time.sleep(0.1)
        raise RuntimeError(f"session {sid}'s report was not drawn at its end")
    finally:
        db.close()


def _token(settings) -> tuple[str, str]:
    """A console token (scopes write, fhir) and the bench clinician's password (only a person
    signed in may start motion)."""
    from app.storage import Storage
    storage = Storage(settings.db_path)
    storage.migrate()
    db = storage.connect()
    token = bench_token(db, scopes=("write", "fhir"))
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


def _copies(settings, sid: int, count: int) -> list[int]:
    """``count`` more finished sessions of the same prescription with the same samples and
    stored outcome metrics (as the report workers store them); their ids."""
    from app.storage import Storage, write_transaction
    from app.storage import samples as sample_store
    from app.storage import sessions as store
    db = Storage(settings.db_path).connect()
    original = store.require_session(db, sid)
    blocks = list(sample_store.iter_blocks(db, sid))
    made = []
    for _ in range(count):
        with write_transaction(db):
            copy = store.create_session(db, prescription_id=original["prescription_id"],
                                        patient_id=original["patient_id"], driver="twin",
                                        realtime=False, created_by=original["created_by"])
            store.update_session(db, copy["id"], status="completed",
                                 started_at=original["started_at"],
                                 ended_at=original["ended_at"], metrics=original["metrics"],
                                 dry_run=original["dry_run"])
            sample_store.append_blocks(db, copy["id"], blocks)
            db.execute("INSERT INTO session_outcomes SELECT ?, version, metrics, computed_at "
                       "FROM session_outcomes WHERE session_id = ?", (copy["id"], sid))
        made.append(copy["id"])
    db.close()
    return made
