"""The humerus twist through the server: a ROM version keeps its twist range, a prescription
beyond it is a 422 whose body names humerus_twist, the value, what is allowed and the time."""

import uuid

import pytest


def _patient(api, rom):
    client = api["clinician"]
    pid = client.post("/api/v1/patients", json={"mrn": f"TW-{uuid.uuid4().hex[:10]}",
                                                "name": "Twist", "side": "right"}).json()["id"]
    reply = client.put(f"/api/v1/patients/{pid}/rom", json=rom)
    return pid, reply


def test_a_rom_version_keeps_the_twist_range_the_clinician_set(api):
    pid, reply = _patient(api, {"robot": "exo7", "humerus_twist": {"min_deg": -40,
                                                                   "max_deg": 60}})
    assert reply.status_code == 200, reply.text
    rom = reply.json()
    assert rom["humerus_twist"] == {"min_deg": -40, "max_deg": 60} and rom["given_humerus_twist"]
    second = api["clinician"].put(f"/api/v1/patients/{pid}/rom", json={"robot": "exo7"}).json()
    assert second["humerus_twist"] == {"min_deg": -90, "max_deg": 70}     # the AAOS default
    assert not second["given_humerus_twist"]
    history = api["viewer"].get(f"/api/v1/patients/{pid}/rom/history").json()["versions"]
    assert [v["humerus_twist"]["min_deg"] for v in history] == [-90, -40]


def test_a_twist_range_beyond_anatomy_is_422_naming_it(api):
    _, reply = _patient(api, {"robot": "exo7", "humerus_twist": {"min_deg": -120,
                                                                 "max_deg": 60}})
    body = reply.json()
    assert reply.status_code == 422
    assert body["field"] == "rom.humerus_twist.min_deg" and body["value"] == -120
    assert "-90..70 deg" in body["allowed"]


def test_a_prescription_beyond_the_twist_range_is_422_with_field_value_allowed_and_time(api):
    pid, _ = _patient(api, {"robot": "exo7", "humerus_twist": {"min_deg": -40, "max_deg": 60}})
    reply = api["clinician"].post(f"/api/v1/patients/{pid}/prescriptions",
                                  json={"robot": "exo7", "exercise": "reach_side"})
    body = reply.json()
    assert reply.status_code == 422, body
    assert body["field"] == "humerus_twist" and body["quantity"] == "twist"
    assert body["value"] == pytest.approx(-40.0, abs=0.1) and body["value"] < -40.0
    assert body["allowed"] == "-40.00..60.00 deg" and body["t_s"] > 0
    assert "humerus_twist reaches" in body["detail"]


def test_a_repetition_shorter_than_the_floor_is_422_naming_duration_s(api):
    pid, _ = _patient(api, {"robot": "exo6", "max_velocity_deg_s": 1.0})
    reply = api["clinician"].post(f"/api/v1/patients/{pid}/prescriptions",
                                  json={"robot": "exo6", "exercise": "elbow_lift",
                                        "duration_s": 0.05})
    body = reply.json()
    assert reply.status_code == 422 and body["field"] == "duration_s"
    assert body["value"] == 0.05 and body["allowed"].startswith(">= 0.1")
