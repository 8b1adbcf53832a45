"""Sessions end to end: a real uvicorn server, a real SQLite file, the controller process and
the MuJoCo twin. Start, run to completed, live data, stop with its reason, samples as CSV/JSON.
(Sessions in the interaction modes: tests/test_api_interaction_sessions.py.)"""

import asyncio
import csv
import io
import json
import time
import uuid

import pytest
import websockets

from tests.api_server import clinician, server  # noqa: F401  (fixtures)

ROM = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 0, "max_deg": 100}},
       "max_velocity_deg_s": 30, "max_acceleration_deg_s2": 60}


def _prescription(client, exercise="elbow_flexion", **params):
    pid = client.post("/api/v1/patients", json={
        "mrn": f"S-{uuid.uuid4().hex[:10]}", "name": "Session Patient", "side": "right",
        "mass_kg": 70, "upper_arm_m": 0.30, "forearm_m": 0.25, "hand_m": 0.08}).json()["id"]
    assert client.put(f"/api/v1/patients/{pid}/rom", json=ROM).status_code == 200
    reply = client.post(f"/api/v1/patients/{pid}/prescriptions",
                        json={"robot": "exo6", "exercise": exercise, **params})
    assert reply.status_code == 201, reply.text
    return pid, reply.json()["id"]


def _wait(client, sid, statuses, timeout_s=60.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        session = client.get(f"/api/v1/sessions/{sid}").json()
        if session["status"] in statuses:
            return session
        time.sleep(0.05)
    pytest.fail(f"session {sid} stayed {session['status']}: {session['stop_reason']}")


def test_a_session_runs_on_the_twin_to_completed_with_metrics_and_samples(clinician):
    _, rx = _prescription(clinician, repetitions=1, duration_s=4)
    reply = clinician.post(f"/api/v1/prescriptions/{rx}/sessions",
                           json={"driver": "twin", "realtime": False})
    assert reply.status_code == 202, reply.text
    assert reply.json()["status"] == "pending"
    session = _wait(clinician, reply.json()["id"], ("completed", "stopped", "aborted"))
    assert session["status"] == "completed", session["stop_reason"]
    assert session["dry_run"]["status"] == "completed"
    metrics = session["metrics"]
    assert metrics["tracking_rms_deg"] < 1.0 and metrics["tracking_max_deg"] < 2.0
    lo, hi = metrics["rom_achieved_deg"]["elbow_flexion"]
    assert 0 <= lo < hi <= 100 + 2
    samples = clinician.get(f"/api/v1/sessions/{session['id']}/samples").json()
    n = len(samples["t_s"])
    assert n == session["samples"] and n >= 4 * 100       # 100 Hz over >= 4 s
    assert len(samples["q_deg"][0]) == 6 and samples["joints"][3] == "elbow_flexion"
    text = clinician.get(f"/api/v1/sessions/{session['id']}/samples",
                         headers={"Accept": "text/csv"}).text
    rows = list(csv.reader(io.StringIO(text)))
    assert rows[0][:3] == ["k", "t_s", "phase"] and len(rows) == n + 1


def test_a_realtime_session_streams_live_and_stops_with_its_reason(server, clinician):
    _, rx = _prescription(clinician, repetitions=3, duration_s=6)
    sid = clinician.post(f"/api/v1/prescriptions/{rx}/sessions",
                         json={"driver": "twin", "realtime": True}).json()["id"]
    _wait(clinician, sid, ("running",))
    cookie = "; ".join(f"{k}={v}" for k, v in clinician.cookies.items())
    url = server.url.replace("http", "ws") + f"/api/v1/sessions/{sid}/live"

    async def listen():
        messages = []
        async with websockets.connect(url, additional_headers={"Cookie": cookie}) as ws:
            start = time.monotonic()
            while time.monotonic() - start < 1.0:
                messages.append(json.loads(await ws.recv()))
        return messages

    messages = asyncio.run(listen())
    data = [m for m in messages if "q_deg" in m]
    assert len(data) >= 20                                 # >= 20 Hz over one second
    assert len(data[-1]["q_deg"]) == 6 and len(data[-1]["q_cmd_deg"]) == 6
    assert data[-1]["mode"] == "passive" and data[-1]["assistance"] == [1.0] * 6
    assert data[-1]["tau_cmd_nm"] == [None] * 6          # position control: no torque command
    assert data[-1]["t_s"] > data[0]["t_s"]
    reply = clinician.post(f"/api/v1/sessions/{sid}/stop", json={"reason": "patient asked"})
    assert reply.status_code == 200
    session = _wait(clinician, sid, ("stopped", "completed", "aborted"), timeout_s=5)
    assert session["status"] == "stopped" and session["stop_reason"] == "patient asked"
    again = clinician.post(f"/api/v1/sessions/{sid}/stop")            # idempotent
    assert again.status_code == 200 and again.json()["status"] == "stopped"


def test_the_spastic_arm_is_stopped_ahead_of_the_dry_runs_trip_with_the_twins_reason(clinician):
    """The rehearsal runs ahead of the real arm (tests/test_sessions_rehearsal_ahead.py): its
    trip 2.8 s in stops the real run a lead before it, with the twin's reason."""
    _, rx = _prescription(clinician, exercise="elbow_lift", repetitions=1)
    sid = clinician.post(f"/api/v1/prescriptions/{rx}/sessions",
                         json={"driver": "twin", "realtime": True,
                               "patient_model": "spastic"}).json()["id"]
    session = _wait(clinician, sid, ("completed", "stopped", "aborted"))
    assert session["status"] == "aborted"
    assert session["stop_reason"].startswith("stopped at t=")
    assert "ahead of the twin dry run, which aborted at t=" in session["stop_reason"]
    assert ": elbow_flexion resistance" in session["stop_reason"]
    assert session["dry_run"]["status"] == "aborted" and not session["events"]


def test_a_canopen_session_is_refused_on_a_twin_console(clinician):
    _, rx = _prescription(clinician, repetitions=1, duration_s=2)
    reply = clinician.post(f"/api/v1/prescriptions/{rx}/sessions", json={"driver": "canopen"})
    assert reply.status_code == 422 and "driver" in reply.text and "canopen" in reply.text
