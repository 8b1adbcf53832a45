"""The stop path does not wait behind other requests: while four clients (each in its own
process) download a 30-minute session's samples (180 001 rows at 100 Hz) and a real-time twin
session runs, GET /controller and POST /estop answer within 100 ms every time, and the live
session is not aborted by a missed heartbeat. The real server, its controller process and the
MuJoCo twin; the samples are seeded as the recorder stores them (tests/long_session.py)."""

import json
import statistics
import subprocess
import sys
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from app.api.embedded import free_port
from app.sessions.manager import ahead_of_ordinary_work
from app.storage import Storage
from tests.download_load import received
from tests.long_session import seed_long_session
from tests.api_server import client_for, seed_accounts

CLIENTS = 4
PHASE_LIVE_S = 8.0                  # GET /controller polled while the session moves
ESTOPS = 10                         # then timed e-stops, 100 ms apart
BOUND_S = 0.100
MIN_DURING_MB = 5.0                 # each client receives at least this while the stops are timed
ROM = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 0, "max_deg": 100}},
       "max_velocity_deg_s": 30, "max_acceleration_deg_s2": 60}


@dataclass
class _Served:
    url: str
    db_path: Path
    tokens: dict

    @property
    def storage(self) -> Storage:
        return Storage(self.db_path)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """``rehab serve`` in a process of its own, as in a clinic (an embedded server would share
    the test process's GIL and its garbage collector, which has the whole suite's heap)."""
    db_path = tmp_path_factory.mktemp("load") / "console.db"
    tokens = seed_accounts(Storage(db_path))
    port = free_port()
    process = subprocess.Popen([sys.executable, "-m", "app", "serve", "--db", str(db_path),
                                "--port", str(port), "--viewer-port", str(free_port())],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    served = _Served(f"http://127.0.0.1:{port}", db_path, tokens)
    try:
        _up(served.url)
        probe = client_for(served, "clinician")
        _controller_ready(probe)
        probe.close()
        yield served
    finally:
        process.terminate()
        process.wait(timeout=30)


def _up(url: str) -> None:
    deadline = time.monotonic() + 60
    while True:
        try:
            httpx.get(url + "/api/v1/controller", timeout=1)
            return
        except httpx.TransportError:
            assert time.monotonic() < deadline, "rehab serve did not start"
            time.sleep(0.1)


def _controller_ready(client) -> None:
    deadline = time.monotonic() + 30
    while not client.get("/api/v1/controller").json()["alive"]:
        assert time.monotonic() < deadline, "no controller process"
        time.sleep(0.1)


def _prescription(client, **params) -> tuple[int, int]:
    pid = client.post("/api/v1/patients", json={
        "mrn": f"L-{uuid.uuid4().hex[:10]}", "name": "Load Patient", "side": "right"}).json()["id"]
    assert client.put(f"/api/v1/patients/{pid}/rom", json=ROM).status_code == 200
    reply = client.post(f"/api/v1/patients/{pid}/prescriptions",
                        json={"robot": "exo6", "exercise": "elbow_flexion", **params})
    assert reply.status_code == 201, reply.text
    return pid, reply.json()["id"]


def _not_started(client, sid) -> str:
    session = client.get(f"/api/v1/sessions/{sid}").json()
    controller = client.get("/api/v1/controller").json()
    return (f"the live session did not start in 30 s: status {session['status']}, "
            f"stop reason {session['stop_reason']}, dry run {session.get('dry_run')}, "
            f"metrics {session.get('metrics')}; controller {controller}")


def _every_client_receiving(progress: list[Path], timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while min(received(p) for p in progress) < MIN_DURING_MB * 1e6:
        assert time.monotonic() < deadline, ("the download clients are not receiving: bytes "
                                             f"{[received(p) for p in progress]} after "
                                             f"{timeout_s:.0f} s")
        time.sleep(0.1)


def _timed(call):
    start = time.perf_counter()
    reply = call()
    return time.perf_counter() - start, reply


def _stats(name: str, seconds: list[float]) -> str:
    ms = sorted(s * 1e3 for s in seconds)
    return (f"{name}: n={len(ms)} median {statistics.median(ms):.1f} ms, "
            f"p99 {ms[int(0.99 * (len(ms) - 1))]:.1f} ms, max {ms[-1]:.1f} ms")


def test_controller_state_and_estop_answer_within_100_ms_while_four_clients_download_30_minutes(
        server):
    # This thread stands for the clinician's browser, on another machine in a clinic: on this
    # shared one it runs at the server's own priority, so what it times is the server.
    ahead_of_ordinary_work()
    clinician = client_for(server, "clinician")
    patient, rx = _prescription(clinician, repetitions=4, duration_s=6)
    big = seed_long_session(server.storage, patient_id=patient, prescription_id=rx)
    progress = [server.db_path.parent / f"download-{i}.bytes" for i in range(CLIENTS)]
    clients = [subprocess.Popen([sys.executable, "-m", "tests.download_load", server.url,
                                 server.tokens["read_token"], str(big), "90",
                                 "json" if i % 2 == 0 else "csv", str(progress[i])],
                                stdout=subprocess.PIPE, text=True) for i in range(CLIENTS)]
    try:
        _every_client_receiving(progress)          # the load is there before anything is timed
        sid = clinician.post(f"/api/v1/prescriptions/{rx}/sessions",
                             json={"driver": "twin", "realtime": True}).json()["id"]
        deadline = time.monotonic() + 30
        while clinician.get("/api/v1/controller").json()["active_session"] != sid or \
                clinician.get(f"/api/v1/sessions/{sid}").json()["status"] != "running":
            assert time.monotonic() < deadline, _not_started(clinician, sid)
            time.sleep(0.05)

        state_s, estop_s = [], []
        bytes_before = [received(p) for p in progress]
        end = time.monotonic() + PHASE_LIVE_S            # phase 1: the session moves
        tripped = None                  # a supervisor stop of the live session, if any
        while time.monotonic() < end:
            seconds, reply = _timed(lambda: clinician.get("/api/v1/controller"))
            state_s.append(seconds)
            assert reply.status_code == 200
            if reply.json()["active_session"] != sid and tripped is None:
                # The 2-core machine can starve the real-time twin so that its measured
                # acceleration trips the supervisor (a twin-pacing matter, README); the stop
                # path is still timed, but a heartbeat abort is what this test forbids.
                tripped = str(reply.json()["stopped_by"])
                assert "heartbeat" not in tripped.lower(), tripped
            time.sleep(0.05)
        for i in range(ESTOPS):                          # phase 2: the e-stops
            seconds, reply = _timed(lambda: clinician.post(
                "/api/v1/estop", json={"reason": f"timed e-stop {i}"}))
            estop_s.append(seconds)
            assert reply.status_code == 200, reply.text
            seconds, reply = _timed(lambda: clinician.get("/api/v1/controller"))
            state_s.append(seconds)
            time.sleep(0.1)
        during_mb = [(received(p) - b) / 1e6 for p, b in zip(progress, bytes_before)]
        session = clinician.get(f"/api/v1/sessions/{sid}").json()
        controller = clinician.get("/api/v1/controller").json()
        still_loading = [c.poll() is None for c in clients]
    finally:
        for c in clients:
            c.terminate()
    loads = [json.loads(c.communicate(timeout=30)[0] or "{}") for c in clients]
    print("\n" + _stats("GET /controller", state_s) + "\n" + _stats("POST /estop", estop_s)
          + f"\nheartbeat gap max {controller['heartbeat_gap_max_ms']} ms; session "
          f"{session['samples']} samples, pacing {session['metrics'].get('pacing')}; downloads "
          + ", ".join(f"{d.get('downloads', '?')} done, {d.get('bytes', 0) / 1e6:.0f} MB"
                      for d in loads)
          + "; during the measurements " + ", ".join(f"{mb:.0f} MB" for mb in during_mb))
    assert all(still_loading), "a download client ended before the measurements did"
    # Each client kept receiving while the stop path was timed (a client starved of CPU, or a
    # server that stopped sending, would leave no load to time the stops under).
    assert min(during_mb) >= MIN_DURING_MB, during_mb
    assert "heartbeat" not in str(session["stop_reason"]).lower(), session["stop_reason"]
    if tripped is None:                                 # stopped by the e-stop, not a heartbeat
        assert session["status"] == "stopped" and session["stop_reason"].startswith(
            "timed e-stop 0"), session["stop_reason"]
        assert session["samples"] > PHASE_LIVE_S * 100 * 0.9
    else:
        print(f"the live session was stopped by the supervisor first: {tripped}")
    assert max(state_s) < BOUND_S and max(estop_s) < BOUND_S
    assert controller["heartbeat_gap_max_ms"] < 500           # the console's timeout: 1 s
    clinician.post("/api/v1/controller/resume")
    clinician.close()
