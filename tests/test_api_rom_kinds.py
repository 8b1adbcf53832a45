"""Active and passive ROM apart over REST (on SQLite and PostgreSQL): passive (the default) bounds
motion, active is kept beside it; a ROM assessment's proposal is stored, not applied, until the
clinician confirms it; a demonstration's samples become a custom exercise."""

import numpy as np
import pytest

from app.kinematics import load_robot
from tests.api_server import new_patient
from tests.test_api_custom_exercises import reach_motion

PASSIVE = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 10, "max_deg": 95}}}
ACTIVE = {"robot": "exo6", "kind": "active",
          "joints": {"elbow_flexion": {"min_deg": 30, "max_deg": 70}}}


@pytest.fixture
def pid(api):
    return new_patient(api["clinician"], "KIND")


def test_active_and_passive_rom_are_stored_apart_and_passive_bounds_motion(api, pid):
    c, viewer = api["clinician"], api["viewer"]
    passive = c.put(f"/api/v1/patients/{pid}/rom", json=PASSIVE).json()
    active = c.put(f"/api/v1/patients/{pid}/rom", json=ACTIVE).json()
    assert (passive["kind"], passive["version"]) == ("passive", 1)
    assert (active["kind"], active["version"]) == ("active", 2)
    assert viewer.get(f"/api/v1/patients/{pid}/rom").json() == passive
    assert viewer.get(f"/api/v1/patients/{pid}/rom", params={"kind": "active"}).json() == active
    both = viewer.get(f"/api/v1/patients/{pid}/rom/history").json()["versions"]
    assert [v["kind"] for v in both] == ["active", "passive"]
    only = viewer.get(f"/api/v1/patients/{pid}/rom/history", params={"kind": "active"}).json()
    assert only["versions"] == [active]
    rx = c.post(f"/api/v1/patients/{pid}/prescriptions",
                json={"robot": "exo6", "exercise": "elbow_flexion", "repetitions": 1})
    assert rx.status_code == 201, rx.text
    assert rx.json()["rom"]["joints"]["elbow_flexion"] == {"min_deg": 10, "max_deg": 95}
    bad = c.get(f"/api/v1/patients/{pid}/rom", params={"kind": "both"})
    assert bad.status_code == 422 and "kind" in bad.text


def test_no_active_rom_yet_is_404(api, pid):
    api["clinician"].put(f"/api/v1/patients/{pid}/rom", json=PASSIVE)
    reply = api["viewer"].get(f"/api/v1/patients/{pid}/rom", params={"kind": "active"})
    assert reply.status_code == 404 and "active ROM profile" in reply.text


def test_a_proposal_is_stored_not_applied_until_the_clinician_confirms_it(api, pid):
    c = api["clinician"]
    c.put(f"/api/v1/patients/{pid}/rom", json=PASSIVE)
    reply = c.post(f"/api/v1/patients/{pid}/rom/proposals", json={
        "robot": "exo6", "kind": "active",
        "reached": {"elbow_flexion": {"min_deg": 25.2, "max_deg": 88.7},
                    "shoulder_flexion": {"min_deg": 40.0, "max_deg": 40.5}}})
    assert reply.status_code == 201, reply.text
    proposal = reply.json()
    assert proposal["status"] == "proposed" and proposal["source"] == "reached"
    assert proposal["rom"]["joints"]["elbow_flexion"] == {"min_deg": 25.2, "max_deg": 88.7}
    assert proposal["joints"]["elbow_flexion"]["assessed"]
    assert not proposal["joints"]["shoulder_flexion"]["assessed"]        # moved < 2 deg
    assert proposal["rom"]["joints"]["shoulder_flexion"] == {"min_deg": 0.0, "max_deg": 100.0}
    # not applied: no active ROM, the passive one unchanged
    assert c.get(f"/api/v1/patients/{pid}/rom", params={"kind": "active"}).status_code == 404
    assert c.get(f"/api/v1/patients/{pid}/rom").json()["version"] == 1
    listed = api["viewer"].get(f"/api/v1/patients/{pid}/rom/proposals").json()["proposals"]
    assert [p["id"] for p in listed] == [proposal["id"]]

    confirmed = c.post(f"/api/v1/patients/{pid}/rom/proposals/{proposal['id']}/confirm")
    assert confirmed.status_code == 200, confirmed.text
    rom = confirmed.json()
    assert (rom["kind"], rom["version"]) == ("active", 2)
    assert rom["joints"]["elbow_flexion"] == {"min_deg": 25.2, "max_deg": 88.7}
    assert c.get(f"/api/v1/patients/{pid}/rom", params={"kind": "active"}).json() == rom
    assert c.get(f"/api/v1/patients/{pid}/rom").json()["version"] == 1   # passive unchanged
    again = c.get(f"/api/v1/patients/{pid}/rom/proposals/{proposal['id']}").json()
    assert again["status"] == "confirmed" and again["rom_version_id"] == rom["id"]
    twice = c.post(f"/api/v1/patients/{pid}/rom/proposals/{proposal['id']}/confirm")
    assert twice.status_code == 409 and "confirmed already" in twice.text


@pytest.mark.parametrize("body, field", [
    ({"robot": "exo6", "kind": "active"}, "reached/session_id"),
    ({"robot": "exo6", "kind": "active", "session_id": 1,
      "reached": {"elbow_flexion": {"min_deg": 20, "max_deg": 80}}}, "reached/session_id"),
    ({"robot": "exo6", "kind": "active",
      "reached": {"wrist_deviation": {"min_deg": 0, "max_deg": 10}}}, "reached"),
    ({"robot": "exo6", "kind": "sideways",
      "reached": {"elbow_flexion": {"min_deg": 20, "max_deg": 80}}}, "kind"),
])
def test_a_bad_proposal_is_422_naming_the_field(api, pid, body, field):
    reply = api["clinician"].post(f"/api/v1/patients/{pid}/rom/proposals", json=body)
    assert reply.status_code == 422, reply.text
    assert field in reply.text
    assert api["viewer"].get(f"/api/v1/patients/{pid}/rom/proposals").json() == {
        "proposals": []}


def test_a_viewer_can_read_but_not_propose_or_confirm(api, pid):
    body = {"robot": "exo6", "kind": "passive",
            "reached": {"elbow_flexion": {"min_deg": 20, "max_deg": 80}}}
    assert api["viewer"].post(f"/api/v1/patients/{pid}/rom/proposals",
                              json=body).status_code == 403
    made = api["write_token"].post(f"/api/v1/patients/{pid}/rom/proposals", json=body).json()
    assert api["viewer"].post(f"/api/v1/patients/{pid}/rom/proposals/{made['id']}/confirm"
                              ).status_code == 403
    assert api["viewer"].get(f"/api/v1/patients/{pid}/rom/proposals/{made['id']}"
                             ).json()["status"] == "proposed"


def demonstrated_motion(robot_id: str = "exo6"):
    """The custom-exercise tests' reach, 6 s at 100 Hz: (t_s, q_deg in robot joint
    coordinates)."""
    q = reach_motion(load_robot(robot_id))
    return np.arange(len(q)) * 0.01, np.degrees(q)


def test_a_demonstration_is_saved_as_a_custom_exercise_and_prescribed(api, pid):
    c = api["clinician"]
    c.put(f"/api/v1/patients/{pid}/rom", json=PASSIVE)
    t_s, q_deg = demonstrated_motion()
    reply = c.post(f"/api/v1/patients/{pid}/exercises/demonstrations", json={
        "robot": "exo6", "name": "shown reach", "t_s": t_s.tolist(), "q_deg": q_deg.tolist()})
    assert reply.status_code == 201, reply.text
    exercise = reply.json()
    assert exercise["source"]["kind"] == "demonstration"
    assert exercise["source"]["file"] == "recorded samples"
    far = max(exercise["keyframes"], key=lambda k: k["posture_deg"]["elbow_flexion"])
    assert abs(far["posture_deg"]["elbow_flexion"] - 80) <= 1.0
    assert abs(far["posture_deg"]["shoulder_flexion"] - 40) <= 1.0
    assert exercise["plan"]["duration_s"] > 4.0
    listed = c.get(f"/api/v1/patients/{pid}/exercises").json()["exercises"]
    assert [e["id"] for e in listed] == [exercise["id"]]
    rx = c.post(f"/api/v1/patients/{pid}/prescriptions",
                json={"robot": "exo6", "exercise": exercise["exercise"], "repetitions": 1})
    assert rx.status_code == 201, rx.text


@pytest.mark.parametrize("change, field", [
    ({"t_s": [0.0, 0.01]}, "q_deg"),                           # 2 times, 600 rows of angles
    ({"t_s": None}, "session_id/t_s"),
    ({"q_deg": [[0.0] * 5] * 600}, "q_deg"),                   # exo6 has 6 joints
    ({"t_s": [0.0] * 600}, "t_s"),                             # not increasing
])
def test_a_bad_demonstration_is_422_naming_the_field(api, pid, change, field):
    t_s, q_deg = demonstrated_motion()
    body = {"robot": "exo6", "name": "bad", "t_s": t_s.tolist(), "q_deg": q_deg.tolist()}
    body.update(change)
    reply = api["clinician"].post(f"/api/v1/patients/{pid}/exercises/demonstrations",
                                  json={k: v for k, v in body.items() if v is not None})
    assert reply.status_code == 422, reply.text
    assert field in reply.text
