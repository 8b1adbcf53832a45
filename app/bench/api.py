"""API load: authenticated ``GET /api/v1/patients`` (50 patients) under ``wrk``, on each engine.

The console runs as ``rehab serve`` in a subprocess on a fresh database (a SQLite file in a
temporary folder; then a database of a throw-away PostgreSQL cluster, when PostgreSQL's server
programs are installed) with 50 patients and a read token; Debian's ``wrk`` (``apt-get install
-y wrk``) loads it at 50 and at 5 connections, idle and again while a real-time twin session
runs. Targets (issue 7), on each engine, idle and beside the session: >= 1500 requests/s at 50
connections with p99 <= 100 ms; p99 <= 10 ms at 5 connections (each row says whether it met
its target; none fails the run). On PostgreSQL (issue 20): at least 0.7x the requests/s SQLite
served at 50 connections in the same run, idle and beside the session (the PostgreSQL rows'
target is 1 / (0.7 x SQLite's idle requests/s)). Each engine also reports the recorder's
samples written per second.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

from app.bench import Timing
from app.bench.clinician import bench_token, seed_clinician, signed_in
from app.bench.recording import recorder_writes
from app.storage.scratch_cluster import ClusterUnavailable, start_cluster, stop_cluster

PATIENTS = 50
TARGET_RPS = 1500.0
PG_SHARE = 0.7                   # PostgreSQL's GET /patients at 50 connections, of SQLite's
_UNITS = {"us": 1e-6, "ms": 1e-3, "s": 1.0}


def run(*, quick: bool) -> list[Timing]:
    wrk = shutil.which("wrk")
    if wrk is None:
        raise RuntimeError("the api suite needs wrk: apt-get install -y wrk")
    seconds = 2 if quick else 8
    with tempfile.TemporaryDirectory(prefix="rehab-bench-") as folder:
        timings = _engine(wrk, Path(folder) / "console.db", seconds, "", quick)
    try:
        cluster = start_cluster(durable=True)
    except ClusterUnavailable:
        return timings                   # SQLite only: no PostgreSQL server programs here
    try:
        sqlite_rps = 1.0 / timings[0].per_item_s
        pg = _engine(wrk, cluster.new_database(), seconds, ", postgresql", quick,
                     target_rps=PG_SHARE * sqlite_rps)
    finally:
        stop_cluster(cluster)
    return timings + pg


def _engine(wrk: str, db, seconds: int, engine: str, quick: bool,
            target_rps: float = TARGET_RPS) -> list[Timing]:
    """The load (idle, then beside a real-time session) on the database ``db``, and the
    recorder's writes into it."""
    read_token, password = _seed(db)
    port = _free_port()
    server = _start(db, port)
    try:
        url = f"http://127.0.0.1:{port}"
        _wait(url, read_token, server)
        timings = _load(wrk, url, read_token, seconds, engine, target_rps)
        session = _start_session(url, password)
        if session is not None:
            timings += _load(wrk, url, read_token, seconds, f"{engine}, rt session",
                             target_rps)
            _check_session(url, password, session)
    finally:
        server.terminate()
        server.wait(timeout=30)
    written = recorder_writes(db, 6_000 if quick else 60_000)
    return timings + [written._replace(suite="api", name=written.name + engine)]


def _seed(db_path: Path | str) -> tuple[str, str]:
    """50 patients, a read token for the load and a clinician for the session: (token,
    the clinician's password)."""
    from app.storage import Storage
    from app.storage import patients
    storage = Storage(db_path)
    storage.migrate()
    db = storage.connect()
    with db.atomic():
        for i in range(PATIENTS):
            # patient 1 (right, as exo6 is built) runs the session
            patients.create_patient(db, {"mrn": f"BENCH-{i:03d}", "name": f"Bench Patient {i}",
                                         "side": "left" if i % 2 else "right",
                                         "height_m": 1.6 + i / 250, "mass_kg": 60 + i % 30,
                                         "forearm_m": 0.25})
    token = bench_token(db, name="bench-read")
    password = seed_clinician(db)
    db.close()
    return token, password


def _free_port() -> int:
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(db_path: Path | str, port: int) -> subprocess.Popen:
    env = {**os.environ, "REHAB_ADMIN_PASSWORD": "bench admin password"}
    return subprocess.Popen([sys.executable, "-m", "app", "serve", "--port", str(port),
                             "--db", str(db_path)], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def _wait(url: str, token: str, server: subprocess.Popen) -> None:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if server.poll() is not None:
            raise RuntimeError("rehab serve exited during start-up")
        try:
            if httpx.get(url + "/api/v1/patients", headers=_auth(token)).status_code == 200:
                return
        except httpx.TransportError:
            pass
        time.sleep(0.2)
    raise RuntimeError("rehab serve did not answer within 60 s")


def _auth(token: str) -> dict:
    return {"Authorization": f"Bearer {token}"}


def _load(wrk: str, url: str, token: str, seconds: int, label: str,
          target_rps: float) -> list[Timing]:
    out = []
    for connections, p99_target in ((50, 0.100), (5, 0.010)):
        rps, p99, requests = _wrk(wrk, url + "/api/v1/patients", token, connections, seconds)
        out.append(Timing("api", f"GET /patients {connections} conns{label}", requests,
                          "request", 1.0 / rps, 1.0 / target_rps if connections == 50 else None))
        out.append(Timing("api", f"GET /patients p99 {connections} conns{label}", requests,
                          "request", p99, p99_target))
    return out


def _wrk(wrk: str, url: str, token: str, connections: int, seconds: int):
    """(requests/s, p99 latency [s], requests) of one wrk run; non-2xx answers fail it."""
    run = subprocess.run([wrk, "-t1", f"-c{connections}", f"-d{seconds}s", "--latency",
                          "-H", f"Authorization: Bearer {token}", url],
                         capture_output=True, text=True, check=True)
    text = run.stdout
    if "Non-2xx" in text:
        raise RuntimeError("wrk saw non-2xx answers:\n" + text)
    rps = float(re.search(r"Requests/sec:\s+([\d.]+)", text).group(1))
    value, unit = re.search(r"99%\s+([\d.]+)(us|ms|s)", text).groups()
    requests = int(re.search(r"(\d+) requests in", text).group(1))
    return rps, float(value) * _UNITS[unit], requests


def _start_session(url: str, password: str) -> int | None:
    """A real-time twin session of the elbow lift for patient 1 (None: no session runtime)."""
    client = signed_in(url, password)
    client.put("/api/v1/patients/1/rom", json={"robot": "exo6"}).raise_for_status()
    prescription = client.post("/api/v1/patients/1/prescriptions",
                               json={"robot": "exo6", "exercise": "elbow_lift",
                                     "repetitions": 2}).json()
    reply = client.post(f"/api/v1/prescriptions/{prescription['id']}/sessions",
                        json={"driver": "twin", "realtime": True})
    if reply.status_code != 202:
        return None
    sid = reply.json()["id"]
    deadline = time.monotonic() + 60
    while client.get(f"/api/v1/sessions/{sid}").json()["status"] == "pending":
        if time.monotonic() > deadline:
            raise RuntimeError("the bench session did not start")
        time.sleep(0.1)
    return sid


def _check_session(url: str, password: str, sid: int) -> None:
    """The session ran on under load: still running (or completed), never aborted by a missed
    heartbeat or an overrun; then it is stopped."""
    client = signed_in(url, password)
    session = client.get(f"/api/v1/sessions/{sid}").json()
    client.post(f"/api/v1/sessions/{sid}/stop", json={"reason": "bench over"})
    if session["status"] not in ("running", "completed"):
        raise RuntimeError(f"the real-time session under load ended {session['status']}: "
                           f"{session['stop_reason']}")
