"""Stops over REST that nothing loses: a Stop or e-stop sent before the run moves (during the twin
dry run) means it never moves; a controller process that dies interrupts its session, says so on
GET /controller and answers Stop and e-stop with 503 until its replacement is up, latched. The
real server, its controller process and the MuJoCo twin."""

import os
import signal
import time
import uuid

import pytest

from tests.api_server import client_for, controller_server

ROM = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 0, "max_deg": 100}},
       "max_velocity_deg_s": 30, "max_acceleration_deg_s2": 60}
FINAL = ("completed", "stopped", "aborted", "interrupted")


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    live = controller_server(tmp_path_factory.mktemp("stops"), controller_restarts=1)
    yield live
    live.stop()


@pytest.fixture(scope="module")
def clinician(server):
    client = client_for(server, "clinician")
    yield client
    client.close()


def _prescription(client, **params) -> int:
    pid = client.post("/api/v1/patients", json={
        "mrn": f"T-{uuid.uuid4().hex[:10]}", "name": "Stop Patient", "side": "right"}).json()["id"]
    assert client.put(f"/api/v1/patients/{pid}/rom", json=ROM).status_code == 200
    reply = client.post(f"/api/v1/patients/{pid}/prescriptions",
                        json={"robot": "exo6", "exercise": "elbow_flexion", **params})
    assert reply.status_code == 201, reply.text
    return reply.json()["id"]


def _start(client, rx, realtime=True) -> dict:
    reply = client.post(f"/api/v1/prescriptions/{rx}/sessions",
                        json={"driver": "twin", "realtime": realtime})
    assert reply.status_code == 202, reply.text
    return reply.json()


def _wait(client, sid, statuses, timeout_s=60.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        session = client.get(f"/api/v1/sessions/{sid}").json()
        if session["status"] in statuses:
            return session
        time.sleep(0.02)
    pytest.fail(f"session {sid} stayed {session['status']}: {session['stop_reason']}")


def _controller(client, until, timeout_s=30.0) -> dict:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        state = client.get("/api/v1/controller").json()
        if until(state):
            return state
        time.sleep(0.02)
    pytest.fail(f"the controller stayed {state}")


def test_a_stop_sent_during_the_dry_run_means_the_session_never_moves(clinician):
    rx = _prescription(clinician, repetitions=1, duration_s=60)    # a dry run of about 1 s
    sid = _start(clinician, rx)["id"]
    assert clinician.post(f"/api/v1/sessions/{sid}/stop",
                          json={"reason": "patient not ready"}).status_code == 200
    session = _wait(clinician, sid, FINAL)
    assert (session["status"], session["stop_reason"]) == ("stopped", "patient not ready")
    assert session["samples"] == 0 and session["started_at"] is None      # it never moved


def test_an_estop_sent_during_the_dry_run_means_the_session_never_moves_and_latches(clinician):
    rx = _prescription(clinician, repetitions=1, duration_s=60)
    sid = _start(clinician, rx)["id"]
    reply = clinician.post("/api/v1/estop", json={"reason": "STOP ALL MOTION"})
    assert reply.status_code == 200 and reply.json()["stopped_by"] == "STOP ALL MOTION"
    session = _wait(clinician, sid, FINAL)
    assert (session["status"], session["stop_reason"]) == ("stopped", "STOP ALL MOTION")
    assert session["samples"] == 0
    refused = _wait(clinician, _start(clinician, rx, realtime=False)["id"], FINAL)
    assert refused["status"] == "aborted" and refused["samples"] == 0
    assert refused["stop_reason"] == "motion is stopped (STOP ALL MOTION); resume first"
    resumed = clinician.post("/api/v1/controller/resume").json()
    assert resumed["resumed"] is True and resumed["stopped_by"] is None


def test_a_dead_controller_interrupts_its_session_and_stops_answer_503_until_a_latched_restart(
        server, clinician):
    rx = _prescription(clinician, repetitions=3, duration_s=6)
    sid = _start(clinician, rx)["id"]
    deadline = time.monotonic() + 30
    while clinician.get(f"/api/v1/sessions/{sid}").json()["samples"] < 50:   # it moves
        assert time.monotonic() < deadline, "no samples arrived"
        time.sleep(0.05)
    pid = server.server.config.app.state.sessions._controller.process.pid
    os.kill(pid, signal.SIGKILL)

    session = _wait(clinician, sid, FINAL, timeout_s=10)
    assert session["status"] == "interrupted", session
    assert session["stop_reason"].startswith("the controller process died (exit code -9)")
    assert session["samples"] >= 50                      # what it had sent is kept
    state = clinician.get("/api/v1/controller").json()
    assert state["alive"] is False and state["active_session"] is None
    assert "controller process died" in state["down"]
    stop = clinician.post(f"/api/v1/sessions/{sid}/stop")
    estop = clinician.post("/api/v1/estop")
    for reply in (stop, estop):
        assert reply.status_code == 503, reply.text
        message = reply.json()["detail"]
        assert message.startswith("the stop was not delivered: the controller process died")
        assert "a new controller is starting" in message
    refused = clinician.post(f"/api/v1/prescriptions/{rx}/sessions", json={"driver": "twin"})
    assert refused.status_code == 503 and "controller process died" in refused.text

    state = _controller(clinician, lambda s: s["alive"])          # the replacement is up...
    assert state["restarts"] == 1 and state["down"] is None
    assert state["stopped_by"].startswith("the controller process died")   # ...latched
    assert clinician.post(f"/api/v1/sessions/{sid}/stop").status_code == 200
    latched = _wait(clinician, _start(clinician, rx, realtime=False)["id"], FINAL)
    assert latched["status"] == "aborted" and latched["samples"] == 0
    assert "resume first" in latched["stop_reason"]
    assert clinician.post("/api/v1/controller/resume").json()["resumed"] is True
    short = _prescription(clinician, repetitions=1, duration_s=2)
    again = _wait(clinician, _start(clinician, short, realtime=False)["id"], FINAL)
    assert again["status"] == "completed", again["stop_reason"]
