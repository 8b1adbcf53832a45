"""ROM profiles through the server: every PUT is a new version, checked against the device."""

import pytest

from tests.api_server import new_patient

ROM = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 10, "max_deg": 95}},
       "max_velocity_deg_s": 15, "max_acceleration_deg_s2": 30}


@pytest.fixture
def pid(api):
    return new_patient(api["clinician"], "ROM")


def test_a_put_saves_version_1_with_the_device_range_for_joints_left_out(api, pid):
    reply = api["clinician"].put(f"/api/v1/patients/{pid}/rom", json=ROM)
    assert reply.status_code == 200, reply.text
    rom = reply.json()
    assert rom["version"] == 1 and rom["given_joints"] == ["elbow_flexion"]
    assert rom["joints"]["elbow_flexion"] == {"min_deg": 10, "max_deg": 95}
    assert rom["joints"]["shoulder_flexion"] == {"min_deg": 0, "max_deg": 100}   # exo6 device
    assert rom["created_by"] == "user:clinician"
    assert api["viewer"].get(f"/api/v1/patients/{pid}/rom").json() == rom


def test_every_put_is_a_new_version_and_history_keeps_them_all(api, pid):
    first = api["clinician"].put(f"/api/v1/patients/{pid}/rom", json=ROM).json()
    narrower = {**ROM, "joints": {"elbow_flexion": {"min_deg": 20, "max_deg": 80}}}
    second = api["write_token"].put(f"/api/v1/patients/{pid}/rom", json=narrower).json()
    history = api["viewer"].get(f"/api/v1/patients/{pid}/rom/history").json()["versions"]
    assert [v["version"] for v in history] == [2, 1]
    assert history == [second, first]
    assert api["viewer"].get(f"/api/v1/patients/{pid}/rom",
                             params={"robot": "exo6"}).json() == second


def test_versions_are_per_robot(api, pid):
    api["clinician"].put(f"/api/v1/patients/{pid}/rom", json=ROM)
    exo7 = api["clinician"].put(f"/api/v1/patients/{pid}/rom", json={"robot": "exo7"}).json()
    assert exo7["version"] == 1
    assert api["viewer"].get(f"/api/v1/patients/{pid}/rom",
                             params={"robot": "exo6"}).json()["robot"] == "exo6"
    assert len(api["viewer"].get(f"/api/v1/patients/{pid}/rom/history",
                                 params={"robot": "exo7"}).json()["versions"]) == 1


@pytest.mark.parametrize("joints, field", [
    ({"elbow_flexion": {"min_deg": -5, "max_deg": 90}}, "rom.elbow_flexion.min_deg"),
    ({"elbow_flexion": {"min_deg": 0, "max_deg": 130}}, "rom.elbow_flexion.max_deg"),
    ({"elbow_flexion": {"min_deg": 80, "max_deg": 20}}, "rom.elbow_flexion"),
    ({"wrist_deviation": {"min_deg": 0, "max_deg": 10}}, "rom.joints"),      # not on exo6
    ({"elbow_flexion": {"min_deg": 0}}, "joints.elbow_flexion.max_deg"),
])
def test_a_range_outside_the_device_or_malformed_is_422_naming_it(api, pid, joints, field):
    reply = api["clinician"].put(f"/api/v1/patients/{pid}/rom", json={**ROM, "joints": joints})
    assert reply.status_code == 422 and reply.json()["field"] == field
    assert api["viewer"].get(f"/api/v1/patients/{pid}/rom/history").json() == {"versions": []}


@pytest.mark.parametrize("caps, field", [({"max_velocity_deg_s": 0.5}, "max_velocity_deg_s"),
                                         ({"max_acceleration_deg_s2": 5000},
                                          "max_acceleration_deg_s2")])
def test_caps_out_of_bounds_are_422(api, pid, caps, field):
    reply = api["clinician"].put(f"/api/v1/patients/{pid}/rom", json={**ROM, **caps})
    assert reply.status_code == 422 and reply.json()["field"] == field


def test_an_unknown_robot_in_the_body_is_422(api, pid):
    reply = api["clinician"].put(f"/api/v1/patients/{pid}/rom", json={**ROM, "robot": "exo9"})
    assert reply.status_code == 422 and reply.json()["field"] == "robot"


def test_no_rom_yet_is_404(api, pid):
    assert api["viewer"].get(f"/api/v1/patients/{pid}/rom").status_code == 404
