"""``GET /controller`` shows the station's drive references: on a console driving CANopen
(simulated drives on the virtual bus, a real controller process and SQLite file), a session's
driver references every incremental axis at the pose the arm starts in, the session manager
stores it for this station, and every reader sees per axis referenced yes/no, how and when."""

import uuid

import pytest

from app.drives.factory import SIMULATED_CONFIRMATION
from app.kinematics import load_robot
from app.storage import drive_references as store
from tests.api_server import client_for, controller_server, wait_for_session


@pytest.fixture(scope="module")
def canopen_console(tmp_path_factory):
    live = controller_server(tmp_path_factory.mktemp("references"), driver="canopen",
                             station="ward-3")
    clients = {name: client_for(live, name) for name in ("clinician", "viewer", "read_token")}
    yield live, clients
    for client in clients.values():
        client.close()
    live.stop()


def _session(client) -> int:
    pid = client.post("/api/v1/patients", json={
        "mrn": f"DR-{uuid.uuid4().hex[:10]}", "name": "Drive Ref", "side": "right",
        "mass_kg": 70}).json()["id"]
    assert client.put(f"/api/v1/patients/{pid}/rom", json={
        "robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 20, "max_deg": 100}}}
    ).status_code == 200
    rx = client.post(f"/api/v1/patients/{pid}/prescriptions", json={
        "robot": "exo6", "exercise": "elbow_flexion", "repetitions": 1, "duration_s": 2})
    assert rx.status_code == 201, rx.text
    reply = client.post(f"/api/v1/prescriptions/{rx.json()['id']}/sessions",
                        json={"driver": "canopen"})
    assert reply.status_code == 202, reply.text
    return reply.json()["id"]


def test_a_canopen_session_stores_its_references_and_get_controller_shows_them(canopen_console):
    live, clients = canopen_console
    before = clients["viewer"].get("/api/v1/controller").json()
    assert before["station"] == "ward-3" and before["drive_references"] == []
    sid = _session(clients["clinician"])
    session = wait_for_session(clients["clinician"], sid, ("completed", "stopped", "aborted"),
                               timeout_s=120)
    # The references are reported when the driver is built, before it is enabled: whatever
    # ended the run (on a loaded 2-core machine a late SYNC can), they are stored and shown.
    assert session["status"] in ("completed", "stopped", "aborted"), session
    for name in ("viewer", "read_token"):
        state = clients[name].get("/api/v1/controller")
        assert state.status_code == 200, state.text
        axes = state.json()["drive_references"]
        assert [(a["robot"], a["joint"], a["referenced"], a["method"]) for a in axes] == [
            ("exo6", j, True, "confirmed_pose") for j in load_robot("exo6").joint_names]
        assert all(a["by_whom"] == SIMULATED_CONFIRMATION and a["at"] and
                   isinstance(a["zero_offset_counts"], int) for a in axes)
    db = live.storage.connect()
    try:
        rows = store.current_references(db, station="ward-3", robot="exo6")
        assert [r["node_id"] for r in rows] == [1, 2, 3, 4, 5, 6]
        assert all(r["power_marker"] for r in rows)             # kept for the next start-up
        assert store.current_references(db, station="another") == []
    finally:
        db.close()
