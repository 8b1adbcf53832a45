"""kill -9 of the console during a real-time session: the controller stops the arm by itself,
the restarted console reads the session as interrupted, every sample committed before the kill is
still there, and the database passes its integrity check."""

import os
import signal
import sqlite3
import subprocess
import sys
import time
import uuid

import httpx

from app.api.embedded import free_port

PASSWORD = "crash test password 42"


def _serve(db, port):
    env = {**os.environ, "REHAB_ADMIN_PASSWORD": PASSWORD}
    return subprocess.Popen([sys.executable, "-m", "app", "serve", "--db", str(db), "--port",
                             str(port), "--viewer-port", str(free_port())], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _client(port) -> httpx.Client:
    client = httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=30)
    deadline = time.monotonic() + 60
    while True:
        try:
            reply = client.post("/api/v1/auth/login",
                                json={"username": "admin", "password": PASSWORD})
            break
        except httpx.TransportError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)
    assert reply.status_code == 200, reply.text
    client.headers["X-CSRF-Token"] = reply.json()["csrf_token"]
    return client


def _samples(db, sid) -> int:
    with sqlite3.connect(db) as conn:
        return conn.execute("SELECT coalesce(sum(n), 0) FROM sample_blocks WHERE "
                            "session_id = ?", (sid,)).fetchone()[0]


def _children(pid: int) -> list[int]:
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            return [int(p) for p in f.read().split()]
    except OSError:
        return []


def test_kill_9_during_a_realtime_session_interrupts_it_and_loses_nothing_committed(tmp_path):
    db, port = tmp_path / "console.db", free_port()
    server = _serve(db, port)
    try:
        client = _client(port)
        pid = client.post("/api/v1/patients", json={"mrn": f"K-{uuid.uuid4().hex[:8]}",
                                                    "name": "Crash", "side": "right"}).json()["id"]
        assert client.put(f"/api/v1/patients/{pid}/rom",
                          json={"robot": "exo6", "joints": {}}).status_code == 200
        rx = client.post(f"/api/v1/patients/{pid}/prescriptions",
                         json={"robot": "exo6", "exercise": "elbow_lift"}).json()["id"]
        sid = client.post(f"/api/v1/prescriptions/{rx}/sessions",
                          json={"driver": "twin", "realtime": True}).json()["id"]
        deadline = time.monotonic() + 60
        while _samples(db, sid) < 200:                  # two seconds of motion recorded
            assert time.monotonic() < deadline, "no samples arrived"
            time.sleep(0.1)
        controllers = _children(server.pid)
        committed = _samples(db, sid)
        server.send_signal(signal.SIGKILL)
        server.wait(timeout=10)
        client.close()
        for child in controllers:                       # the orphaned controller stops itself
            deadline = time.monotonic() + 10
            while os.path.exists(f"/proc/{child}") and "Z" not in open(
                    f"/proc/{child}/stat").read().split()[2]:
                assert time.monotonic() < deadline, "the controller process kept running"
                time.sleep(0.05)
    finally:
        if server.poll() is None:
            server.kill()
    assert _samples(db, sid) >= committed

    restarted = _serve(db, port)
    try:
        client = _client(port)
        session = client.get(f"/api/v1/sessions/{sid}").json()
        assert session["status"] == "interrupted"
        assert session["samples"] >= committed > 0
        client.close()
    finally:
        restarted.terminate()
        restarted.wait(timeout=20)
    with sqlite3.connect(db) as conn:
        assert conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
