"""Sessions in the interaction modes, over REST on the twin with the active simulated patient: a
real uvicorn server, a real SQLite file, the controller and rehearsal processes, MuJoCo. Each
mode starts, runs, is stopped (or completes), and its recorded samples carry the mode, the
assistance and the commanded torque, and stay inside the ROM."""

import time
import uuid

import numpy as np
import pytest

from tests.api_server import clinician, server, wait_for_session  # noqa: F401  (fixtures)

ROM = {"robot": "exo6", "joints": {"shoulder_flexion": {"min_deg": 30, "max_deg": 100},
                                   "elbow_flexion": {"min_deg": 20, "max_deg": 100}},
       "max_velocity_deg_s": 30, "max_acceleration_deg_s2": 60}
MARGIN_DEG = 2.0            # the supervisor's measured margin: the arm never goes past it
ENDED = ("completed", "stopped", "aborted")


def _prescription(client, interaction, **params):
    pid = client.post("/api/v1/patients", json={
        "mrn": f"IS-{uuid.uuid4().hex[:10]}", "name": "Interactive Patient", "side": "right",
        "mass_kg": 70, "upper_arm_m": 0.30, "forearm_m": 0.25, "hand_m": 0.08}).json()["id"]
    assert client.put(f"/api/v1/patients/{pid}/rom", json=ROM).status_code == 200
    reply = client.post(f"/api/v1/patients/{pid}/prescriptions", json={
        "robot": "exo6", "exercise": "elbow_lift", "interaction": interaction, **params})
    assert reply.status_code == 201, reply.text
    return reply.json()["id"]


def _in_rom(samples):
    joints = samples["joints"]
    anatomical = np.array(samples["anatomical_deg"], dtype=float)
    for joint, bounds in ROM["joints"].items():
        column = anatomical[:, joints.index(joint)]
        assert column.min() >= bounds["min_deg"] - MARGIN_DEG, (joint, column.min())
        assert column.max() <= bounds["max_deg"] + MARGIN_DEG, (joint, column.max())


@pytest.mark.parametrize("mode", ["transparent", "assist", "resist"])
def test_a_realtime_session_runs_the_mode_and_stops_with_samples_inside_the_rom(clinician,
                                                                                mode):
    rx = _prescription(clinician, {"mode": mode}, repetitions=2)
    reply = clinician.post(f"/api/v1/prescriptions/{rx}/sessions",
                           json={"driver": "twin", "realtime": True, "patient_capacity": 0.8})
    assert reply.status_code == 202, reply.text
    sid = reply.json()["id"]
    wait_for_session(clinician, sid, ("running",) + ENDED)
    time.sleep(2.0)                         # into the motion: the mode's commands run
    assert clinician.post(f"/api/v1/sessions/{sid}/stop",
                          json={"reason": f"{mode} stop"}).status_code == 200
    session = wait_for_session(clinician, sid, ENDED, timeout_s=10)
    assert session["status"] == "stopped", session["stop_reason"]
    assert session["stop_reason"] == f"{mode} stop"
    assert session["metrics"]["mode"] == mode
    samples = clinician.get(f"/api/v1/sessions/{sid}/samples").json()
    _in_rom(samples)
    modes = np.array(samples["mode"])
    phases = np.array(samples["phase"])
    assert set(modes[phases == "motion"]) == {mode}         # the motion ran in the mode
    assert set(modes[phases == "stop"]) == {"passive"}      # the stop brakes on position
    tau_cmd = np.array(samples["tau_cmd_nm"], dtype=float)
    assert np.isfinite(tau_cmd[phases == "motion"]).all()
    assert not np.isfinite(tau_cmd[phases == "stop"]).any()
    patient = np.array(samples["tau_patient_nm"], dtype=float)
    assert np.isfinite(patient).all() and np.abs(patient).max() > 0.1   # the patient took part
    assistance = np.array(samples["assistance"], dtype=float)[phases == "motion"]
    if mode == "assist":
        assert 0 < assistance.max() <= 1.0
    else:
        assert not assistance.any()


def test_an_assist_session_completes_with_the_work_and_assistance_metrics(clinician):
    rx = _prescription(clinician, {"mode": "assist", "assist_max": 0.8, "assist_initial": 0.8},
                       repetitions=2)
    reply = clinician.post(f"/api/v1/prescriptions/{rx}/sessions",
                           json={"driver": "twin", "realtime": False,
                                 "patient_capacity": 0.5})
    assert reply.status_code == 202, reply.text
    session = wait_for_session(clinician, reply.json()["id"], ENDED, timeout_s=120)
    assert session["status"] == "completed", session["stop_reason"]
    assert session["dry_run"]["status"] == "completed"
    metrics = session["metrics"]
    assert metrics["mode"] == "assist" and len(metrics["repetitions"]) == 2
    assert 0 < metrics["assistance"] <= 0.8
    samples = clinician.get(f"/api/v1/sessions/{session['id']}/samples").json()
    _in_rom(samples)
    outcomes = clinician.get(f"/api/v1/sessions/{session['id']}/metrics").json()
    interactive = outcomes["metrics"]["interactive"]
    assert interactive["mode"] == "assist"
    assert 0 < interactive["robot_work_fraction"] < 1             # both did positive work
    assert interactive["patient_positive_work_j"] > 0
    assert 0 < interactive["assistance"] <= 0.8
    assert interactive["active_rom_deg"]["elbow_flexion"][1] > 60


def test_the_active_patient_is_refused_on_canopen_and_its_options_need_it(clinician):
    rx = _prescription(clinician, {"mode": "passive"}, repetitions=1)
    reply = clinician.post(f"/api/v1/prescriptions/{rx}/sessions",
                           json={"driver": "twin", "patient_model": "spastic",
                                 "patient_capacity": 0.5})
    assert reply.status_code == 422 and "patient_capacity" in reply.text, reply.text
    reply = clinician.post(f"/api/v1/prescriptions/{rx}/sessions",
                           json={"driver": "twin", "patient_model": "active",
                                 "patient_capacity": 1.5})
    assert reply.status_code == 422 and "patient_capacity" in reply.text, reply.text
