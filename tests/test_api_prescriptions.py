"""Prescriptions through the server: planned within the current ROM, stored exactly, re-made."""

import json
import uuid

import pytest

from app.kinematics import load_robot
from app.trajectory import RomProfile, plan_exercise
from app.trajectory.export import trajectory_document

ROM = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 0, "max_deg": 100}}}
SEGMENTS = {"upper_arm_m": 0.29, "forearm_m": 0.24, "hand_m": 0.08}
P0 = [-90, 45, 0, -90, -90, 90]             # the exo6 paper's elbow lift, robot joint coordinates
P1 = [-90, 90, 0, -30, -90, 90]


def _new_patient(api, rom=ROM):
    client = api["clinician"]
    pid = client.post("/api/v1/patients", json={"mrn": f"RX-{uuid.uuid4().hex[:10]}",
                                                "name": "Rx", "side": "right",
                                                **SEGMENTS}).json()["id"]
    if rom is not None:
        assert client.put(f"/api/v1/patients/{pid}/rom", json=rom).status_code == 200
    return pid


def _prescribe(api, pid, **body):
    return api["clinician"].post(f"/api/v1/patients/{pid}/prescriptions",
                                 json={"robot": "exo6", "exercise": "elbow_lift", **body})


@pytest.fixture(scope="module")
def elbow_lift(api):
    pid = _new_patient(api)
    reply = _prescribe(api, pid, repetitions=2)
    assert reply.status_code == 201, reply.text
    return reply.json()


def test_the_elbow_lift_on_exo6_goes_from_p0_to_p1_in_10_s(elbow_lift):
    assert (elbow_lift["robot"], elbow_lift["exercise"], elbow_lift["repetitions"],
            elbow_lift["duration_s"], elbow_lift["planned_duration_s"]) == (
        "exo6", "elbow_lift", 2, 20.0, 40.0)
    p0, p1 = elbow_lift["keyframes"][:2]
    assert (p0["name"], p0["t_s"], p1["name"], p1["t_s"]) == ("p0", 0.0, "p1", 10.0)
    assert p0["q_deg"] == pytest.approx(P0, abs=1e-9) and p1["q_deg"] == pytest.approx(P1, abs=1e-9)
    assert elbow_lift["rom_version"] == 1 and elbow_lift["rom"]["robot"] == "exo6"
    assert elbow_lift["segments_m"] == {"upper_arm": 0.29, "forearm": 0.24, "hand": 0.08}


def test_the_trajectory_has_the_shape_of_rehab_plan(api, elbow_lift):
    reply = api["read_token"].get(f"/api/v1/prescriptions/{elbow_lift['id']}/trajectory",
                                  params={"rate_hz": 10})
    document = reply.json()
    assert reply.status_code == 200
    assert {"t_s", "q_deg", "qd_deg_s", "qdd_deg_s2", "anatomical_deg", "keyframes",
            "adjustments", "rom", "validation"} <= set(document)
    assert len(document["t_s"]) == 401 and document["t_s"][:3] == [0.0, 0.1, 0.2]
    assert all(len(series) == 401 and len(series[0]) == 6 for series in
               (document["q_deg"], document["qd_deg_s"], document["qdd_deg_s2"],
                document["anatomical_deg"]))
    assert document["q_deg"][0] == pytest.approx(P0) and document["q_deg"][100] == \
        pytest.approx(P1)


def test_the_stored_plan_is_re_made_exactly(api, elbow_lift):
    served = api["viewer"].get(f"/api/v1/prescriptions/{elbow_lift['id']}/trajectory",
                               params={"rate_hz": 1000}).json()
    robot = load_robot("exo6", upper_arm=0.29, forearm=0.24, hand=0.08)
    rom = RomProfile.for_robot(robot, {"elbow_flexion": (0, 100)})
    local = json.loads(json.dumps(trajectory_document(
        plan_exercise(robot, "elbow_lift", rom=rom, repetitions=2), 1000)))
    for key in ("t_s", "q_deg", "qd_deg_s", "qdd_deg_s2", "anatomical_deg"):
        assert served[key] == local[key]                    # bit for bit, 40 001 samples


def test_a_prescription_outside_the_rom_is_422_naming_joint_time_and_angle(api):
    pid = _new_patient(api, {**ROM, "joints": {"elbow_flexion": {"min_deg": 0, "max_deg": 60}}})
    reply = _prescribe(api, pid)
    body = reply.json()
    assert reply.status_code == 422
    assert (body["field"], body["t_s"], body["value"]) == ("elbow_flexion", 0.0,
                                                          pytest.approx(90.0))
    assert "elbow_flexion" in body["detail"] and "90.00°" in body["detail"]
    assert "t=0.000 s" in body["detail"]
    listed = api["viewer"].get(f"/api/v1/patients/{pid}/prescriptions").json()
    assert listed == {"prescriptions": []}


def test_fitting_into_the_rom_is_reported(api):
    pid = _new_patient(api, {**ROM, "joints": {"elbow_flexion": {"min_deg": 0, "max_deg": 60}}})
    reply = _prescribe(api, pid, fit_fraction=0.9)
    assert reply.status_code == 201, reply.text
    assert any(a.startswith("fit: elbow_flexion") for a in reply.json()["adjustments"])


def test_later_rom_changes_leave_the_prescription_as_it_was_made(api):
    pid = _new_patient(api)
    made = _prescribe(api, pid).json()
    api["clinician"].put(f"/api/v1/patients/{pid}/rom", json={
        **ROM, "joints": {"elbow_flexion": {"min_deg": 0, "max_deg": 50}}})
    again = api["viewer"].get(f"/api/v1/prescriptions/{made['id']}").json()
    assert again == made and again["rom"]["joints"]["elbow_flexion"]["max_deg"] == 100
    trajectory = api["viewer"].get(f"/api/v1/prescriptions/{made['id']}/trajectory")
    assert trajectory.status_code == 200


def test_no_rom_on_the_robot_is_422(api):
    reply = _prescribe(api, _new_patient(api, rom=None))
    assert reply.status_code == 422 and reply.json()["field"] == "robot"
    assert "PUT /api/v1/patients/" in reply.json()["detail"]


@pytest.mark.parametrize("body, field", [({"repetitions": 200}, "repetitions"),
                                         ({"exercise": "juggling"}, "exercise"),
                                         ({"robot": "exo9"}, "robot"),
                                         ({"duration_s": 0}, "duration_s"),
                                         ({"fraction": 0.5}, "fraction")])
def test_bad_prescriptions_are_422_naming_the_field(api, body, field):
    reply = _prescribe(api, _new_patient(api), **body)
    assert reply.status_code == 422 and reply.json()["field"] == field, reply.text


def test_a_trajectory_too_large_to_serve_is_422_naming_rate_hz(api):
    long = _prescribe(api, _new_patient(api), repetitions=6).json()
    reply = api["viewer"].get(f"/api/v1/prescriptions/{long['id']}/trajectory",
                              params={"rate_hz": 1000})
    assert reply.status_code == 422 and reply.json()["field"] == "rate_hz"


def test_an_unknown_prescription_is_404(api):
    for path in ("/api/v1/prescriptions/999999", "/api/v1/prescriptions/999999/trajectory"):
        assert api["viewer"].get(path).status_code == 404


@pytest.mark.parametrize("exercise, name", [("elbow_lift", "Elbow lift"),
                                            ("elbow_flexion", "Elbow flexion range of motion")])
def test_a_prescription_names_its_exercise_as_a_person_reads_it(api, exercise, name):
    pid = _new_patient(api)
    made = _prescribe(api, pid, exercise=exercise)
    assert made.status_code == 201, made.text
    read = api["read_token"].get(f"/api/v1/prescriptions/{made.json()['id']}").json()
    [listed] = api["read_token"].get(f"/api/v1/patients/{pid}/prescriptions").json()[
        "prescriptions"]
    assert (made.json()["exercise_name"], read["exercise_name"], listed["exercise_name"]) == (
        name, name, name)
    assert (read["exercise"], listed["exercise"]) == (exercise, exercise)
