"""The composer's posture scene over REST, against a real viewer: ``POST /viewer/postures``
opens the patient's arm in a posture, ``PUT /viewer/postures/{id}`` moves it; a posture beyond
the patient's ROM or the device limits is 422 naming the joint and leaves the view where it
was; clinicians only."""

import uuid

import numpy as np
import pytest

from app.api.embedded import free_port
from app.kinematics import load_robot
from tests.api_server import client_for, seeded_server


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    live = seeded_server(tmp_path_factory.mktemp("postures"), start_viewer=True,
                         viewer_port=free_port())
    clients = {name: client_for(live, name) for name in ("clinician", "viewer", "anonymous")}
    yield live, clients
    for client in clients.values():
        client.close()
    live.stop()


def _patient(client, elbow_deg=None) -> int:
    pid = client.post("/api/v1/patients", json={"mrn": f"PS-{uuid.uuid4().hex[:10]}",
                                                "name": "Posture", "side": "right"}).json()["id"]
    if elbow_deg is not None:
        joints = {"elbow_flexion": {"min_deg": elbow_deg[0], "max_deg": elbow_deg[1]}}
        assert client.put(f"/api/v1/patients/{pid}/rom",
                          json={"robot": "exo6", "joints": joints}).status_code == 200
    return pid


def _shown_deg(live, scene_id) -> np.ndarray:
    viewer = live.server.config.app.state.viewer
    return np.degrees(load_robot("exo6").anatomical_from_q(viewer.posture_target(scene_id).q))


def test_a_posture_is_opened_and_moved_within_the_rom(served):
    live, clients = served
    client = clients["clinician"]
    pid = _patient(client, elbow_deg=(10, 100))
    reply = client.post("/api/v1/viewer/postures", json={
        "patient_id": pid, "robot": "exo6", "posture_deg": {"elbow_flexion": 30}})
    assert reply.status_code == 201, reply.text
    scene = reply.json()
    assert scene["mode"] == "posture" and scene["path"].startswith(f"/posture/{scene['id']}/")
    assert scene["anatomical_deg"]["elbow_flexion"] == pytest.approx(30)
    moved = client.put(f"/api/v1/viewer/postures/{scene['id']}",
                       json={"posture_deg": {"elbow_flexion": 95, "shoulder_flexion": 20}})
    assert moved.status_code == 200, moved.text
    shown = dict(zip(load_robot("exo6").joint_names, _shown_deg(live, scene["id"])))
    assert shown["elbow_flexion"] == pytest.approx(95) and shown["shoulder_flexion"] == \
        pytest.approx(20)


def test_beyond_the_rom_or_the_device_is_422_naming_the_joint_and_the_view_stays(served):
    live, clients = served
    client = clients["clinician"]
    pid = _patient(client, elbow_deg=(10, 100))
    scene = client.post("/api/v1/viewer/postures", json={
        "patient_id": pid, "robot": "exo6", "posture_deg": {"elbow_flexion": 40}}).json()
    before = _shown_deg(live, scene["id"])
    reply = client.put(f"/api/v1/viewer/postures/{scene['id']}",
                       json={"posture_deg": {"elbow_flexion": 101}})
    assert reply.status_code == 422, reply.text
    body = reply.json()
    assert (body["field"], body["value"]) == ("elbow_flexion", pytest.approx(101))
    assert body["allowed"] == "10.00..100.00 deg"
    assert np.array_equal(_shown_deg(live, scene["id"]), before)
    # without a ROM the device's limits bound it
    bare = _patient(client)
    device = load_robot("exo6").model.joints[load_robot("exo6").joint_names.index(
        "elbow_flexion")]
    reply = client.post("/api/v1/viewer/postures", json={
        "patient_id": bare, "robot": "exo6",
        "posture_deg": {"elbow_flexion": device.max_deg + 5}})
    assert reply.status_code == 422 and reply.json()["field"] == "elbow_flexion", reply.text
    reply = client.put(f"/api/v1/viewer/postures/{scene['id']}",
                       json={"posture_deg": {"elbow_flex": 40}})
    assert reply.status_code == 422
    assert (reply.json()["field"], reply.json()["value"]) == ("posture_deg", "elbow_flex")
    assert "elbow_flexion" in reply.json()["allowed"]


def test_an_unknown_scene_is_404_and_only_clinicians_may_move_it(served):
    live, clients = served
    pid = _patient(clients["clinician"])
    assert clients["clinician"].put("/api/v1/viewer/postures/999999",
                                    json={"posture_deg": {}}).status_code == 404
    body = {"patient_id": pid, "robot": "exo6", "posture_deg": {}}
    assert clients["viewer"].post("/api/v1/viewer/postures", json=body).status_code == 403
    assert clients["anonymous"].post("/api/v1/viewer/postures", json=body).status_code == 401
    assert clients["clinician"].post("/api/v1/viewer/postures", json={
        **body, "patient_id": 999999}).status_code == 404
