"""Who may move the arm, and the served resume, end to end: a real server, its controller process
and the MuJoCo twin. Only a clinician or admin signed in at the console starts or resumes motion
(no token, whatever its scopes); anybody authenticated stops it; the resume is ruled in the
controller process on the measured arm; a robot built for the other arm is refused."""

import math
import time
import uuid

import httpx
import pytest

from app.kinematics import load_robot
from app.storage import Storage
from app.storage.audit import list_audit
from tests.api_server import client_for, controller_server

ROM = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 20, "max_deg": 80}},
       "max_velocity_deg_s": 30, "max_acceleration_deg_s2": 60}
ELBOW = 3                                           # exo6's joint order


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    live = controller_server(tmp_path_factory.mktemp("motion"))
    yield live
    live.stop()


@pytest.fixture(scope="module")
def clients(server):
    made = {name: client_for(server, name) for name in
            ("clinician", "viewer", "read_token", "write_token", "fhir_token")}
    yield made
    for client in made.values():
        client.close()


def _patient(client, side="right", **fields) -> int:
    reply = client.post("/api/v1/patients", json={
        "mrn": f"M-{uuid.uuid4().hex[:10]}", "name": "Motion Patient", "side": side, **fields})
    assert reply.status_code == 201, reply.text
    pid = reply.json()["id"]
    assert client.put(f"/api/v1/patients/{pid}/rom", json=ROM).status_code == 200
    return pid


def _prescription(client, pid) -> int:
    reply = client.post(f"/api/v1/patients/{pid}/prescriptions", json={
        "robot": "exo6", "exercise": "elbow_flexion", "repetitions": 1, "duration_s": 2})
    assert reply.status_code == 201, reply.text
    return reply.json()["id"]


def _run_to_end(client, rx, **options) -> dict:
    reply = client.post(f"/api/v1/prescriptions/{rx}/sessions",
                        json={"driver": "twin", "realtime": False, **options})
    assert reply.status_code == 202, reply.text
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        session = client.get(f"/api/v1/sessions/{reply.json()['id']}").json()
        if session["status"] not in ("pending", "running"):
            return session
        time.sleep(0.05)
    pytest.fail("the session did not end")


def _audited_resumes(server) -> list[dict]:
    db = Storage(server.settings.db_path).connect()
    try:
        return [row for row in list_audit(db, limit=50) if row["action"] == "controller.resume"]
    finally:
        db.close()


def test_no_bearer_token_starts_or_resumes_motion_whatever_its_scopes(clients):
    rx = _prescription(clients["clinician"], _patient(clients["clinician"]))
    for name in ("write_token", "read_token", "fhir_token"):
        start = clients[name].post(f"/api/v1/prescriptions/{rx}/sessions", json={})
        resume = clients[name].post("/api/v1/controller/resume")
        assert (start.status_code, resume.status_code) == (403, 403), name
        assert "no token may move the arm" in start.json()["detail"]
        assert "no token may move the arm" in resume.json()["detail"]
    viewer = clients["viewer"].post(f"/api/v1/prescriptions/{rx}/sessions", json={})
    assert viewer.status_code == 403 and "viewer role" in viewer.json()["detail"]


def test_every_authenticated_caller_may_stop_and_nobody_else(server, clients):
    sid = _run_to_end(clients["clinician"], _prescription(clients["clinician"],
                                                          _patient(clients["clinician"])))["id"]
    for name in ("viewer", "read_token", "write_token", "fhir_token"):
        assert clients[name].post("/api/v1/estop").status_code == 200, name
        assert clients[name].post(f"/api/v1/sessions/{sid}/stop").status_code == 200, name
    with httpx.Client(base_url=server.url) as anonymous:
        assert anonymous.post("/api/v1/estop").status_code == 401
    # An e-stop latches: only the explicit resume, by a clinician at the console, lifts it.
    refused = _run_to_end(clients["clinician"], _prescription(clients["clinician"],
                                                              _patient(clients["clinician"])))
    assert refused["status"] == "aborted" and "e-stop" in refused["stop_reason"]
    assert clients["clinician"].post("/api/v1/controller/resume").json()["resumed"] is True


def test_a_left_arm_patient_on_the_right_arm_exo6_is_refused_naming_side(clients):
    clinician = clients["clinician"]
    pid = _patient(clinician, side="left")
    reply = clinician.post(f"/api/v1/patients/{pid}/prescriptions",
                           json={"robot": "exo6", "exercise": "elbow_flexion"})
    assert reply.status_code == 422
    body = reply.json()
    assert (body["field"], body["value"]) == ("side", "left") and "right" in body["allowed"]
    # A side corrected after prescribing: the session start checks it again.
    pid = _patient(clinician)
    rx = _prescription(clinician, pid)
    assert clinician.patch(f"/api/v1/patients/{pid}", json={"side": "left"}).status_code == 200
    start = clinician.post(f"/api/v1/prescriptions/{rx}/sessions", json={"realtime": False})
    assert start.status_code == 422 and start.json()["field"] == "side"


def test_the_patients_body_mass_sizes_the_arm_and_a_missing_one_names_the_default(clients):
    clinician = clients["clinician"]
    heavy = _run_to_end(clinician, _prescription(clinician, _patient(clinician, mass_kg=140)))
    assert heavy["status"] == "completed", heavy["stop_reason"]
    assert heavy["metrics"]["arm"] == {"body_mass_kg": 140.0, "body_mass_source":
                                       "patient record"}
    assert "tracking_rms_deg" in heavy["metrics"]          # the run's metrics joined it
    unknown = _run_to_end(clinician, _prescription(clinician, _patient(clinician)))
    arm = unknown["metrics"]["arm"]
    assert arm["body_mass_kg"] == 75.0 and arm["body_mass_source"].startswith("default 75 kg")


def test_a_resistance_threshold_above_a_joints_ceiling_is_refused_naming_the_joint(clients):
    clinician = clients["clinician"]
    rx = _prescription(clinician, _patient(clinician))
    for given, field in ((100, "interaction_max_nm.shoulder_abduction"),
                         ({"wrist_flexion": 7}, "interaction_max_nm.wrist_flexion"),
                         ({"knee": 1}, "interaction_max_nm.knee")):
        reply = clinician.post(f"/api/v1/prescriptions/{rx}/sessions",
                               json={"realtime": False, "interaction_max_nm": given})
        assert reply.status_code == 422, reply.text
        assert reply.json()["field"] == field


def test_resume_with_the_arm_moved_outside_its_range_is_409_naming_the_joint(server, clients):
    clinician = clients["clinician"]
    session = _run_to_end(clinician, _prescription(clinician, _patient(clinician)))
    assert session["status"] == "completed", session["stop_reason"]
    q_deg = clinician.get(f"/api/v1/sessions/{session['id']}/samples").json()["q_deg"][-1]
    robot = load_robot("exo6")
    anatomical = robot.anatomical_from_q([math.radians(v) for v in q_deg])
    manager = server.server.config.app.state.sessions
    before = len(_audited_resumes(server))

    anatomical[ELBOW] = math.radians(95.0)            # ROM 20..80 (+2 margin); device 0..105
    manager.move_twin_arm_by_hand(robot.q_from_anatomical(anatomical))
    refused = clinician.post("/api/v1/controller/resume")
    assert refused.status_code == 409, refused.text
    body = refused.json()
    assert body["field"] == "elbow_flexion" and abs(abs(body["value"]) - 95.0) < 0.01
    assert "move it back by hand" in body["detail"] and body["allowed"].endswith("deg")

    anatomical[ELBOW] = math.radians(50.0)
    manager.move_twin_arm_by_hand(robot.q_from_anatomical(anatomical))
    resumed = clinician.post("/api/v1/controller/resume")
    assert resumed.status_code == 200 and resumed.json()["resumed"] is True
    audited = _audited_resumes(server)[: len(_audited_resumes(server)) - before]
    assert [row["after"]["resumed"] for row in audited] == [True, False]   # newest first
    assert audited[1]["after"]["field"] == "elbow_flexion"


def test_resume_or_a_second_start_while_a_session_moves_is_409_and_leaves_it_running(clients):
    clinician = clients["clinician"]
    rx = _prescription(clinician, _patient(clinician))
    sid = clinician.post(f"/api/v1/prescriptions/{rx}/sessions",
                         json={"driver": "twin", "realtime": True}).json()["id"]
    deadline = time.monotonic() + 30
    while clinician.get(f"/api/v1/sessions/{sid}").json()["status"] == "pending":
        assert time.monotonic() < deadline
        time.sleep(0.02)
    refused = clinician.post("/api/v1/controller/resume")
    assert refused.status_code == 409 and refused.json()["field"] == "session"
    second = clinician.post(f"/api/v1/prescriptions/{rx}/sessions",
                            json={"driver": "twin", "realtime": False})
    assert second.status_code == 409, second.text
    body = second.json()
    assert (body["field"], body["value"]) == ("session", sid)
    assert body["allowed"] == "no session running"
    assert f"session {sid} is moving the arm" in body["detail"]
    assert clinician.get(f"/api/v1/sessions/{sid}").json()["status"] == "running"
    assert clinician.post(f"/api/v1/sessions/{sid}/stop").status_code == 200
