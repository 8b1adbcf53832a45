"""Custom exercises over REST, end to end on a real server with its controller and the twin:
upload a capture (multipart), preview it with the captured ghost, save it, list and read it,
prescribe it by its id, run it on the twin; compose one from postures; refusals name the field."""

import io
import json
import time
import uuid

import numpy as np
from pypdf import PdfReader

from app.kinematics import load_robot
from app.mocap import synthetic_recording, write_qualisys_tsv
from app.trajectory import Quintic
from tests.api_server import clinician, server  # noqa: F401  (fixtures)

ROM = {"robot": "exo6", "joints": {"shoulder_flexion": {"min_deg": 0, "max_deg": 90}},
       "max_velocity_deg_s": 30, "max_acceleration_deg_s2": 60}


def reach_motion(robot) -> np.ndarray:
    """6 s at 100 Hz, q (601, dof) [rad]: shoulder flexion 10 -> 40 deg with the elbow
    20 -> 80 deg, and back."""
    a = np.zeros(robot.dof)
    a[[1, 3]] = np.radians([10, 20])
    b = a.copy()
    b[[1, 3]] = np.radians([40, 80])
    t = np.arange(0, 3.0, 0.01)
    go = Quintic(robot.q_from_anatomical(a), robot.q_from_anatomical(b), 3.0).at(t)[0]
    back = Quintic(robot.q_from_anatomical(b), robot.q_from_anatomical(a), 3.0).at(t)[0]
    return np.concatenate([go, back, robot.q_from_anatomical(a)[None]])


def reach_recording(path, robot_id="exo6"):
    """A 6 s capture of :func:`reach_motion`."""
    robot = load_robot(robot_id)
    q = reach_motion(robot)
    synthetic = synthetic_recording(robot, q, 100.0, prefix="Pat:", noise_m=0.0003,
                                    gaps=(("wrist_radial", 2.0, 0.2),))
    write_qualisys_tsv(synthetic.recording, path)
    return synthetic


def _patient(client):
    pid = client.post("/api/v1/patients", json={
        "mrn": f"MC-{uuid.uuid4().hex[:10]}", "name": "Capture Patient", "side": "right",
        "mass_kg": 70, "upper_arm_m": 0.30, "forearm_m": 0.25, "hand_m": 0.08}).json()["id"]
    assert client.put(f"/api/v1/patients/{pid}/rom", json=ROM).status_code == 200
    return pid


def _upload(client, pid, path, markers, **fields):
    with open(path, "rb") as handle:
        return client.post(f"/api/v1/patients/{pid}/exercises",
                           files={"file": (path.name, handle, "text/tab-separated-values")},
                           data={"robot": "exo6", "markers": json.dumps(markers), **fields})


def test_a_capture_is_uploaded_previewed_saved_prescribed_and_run_on_the_twin(clinician,
                                                                             tmp_path):
    synthetic = reach_recording(tmp_path / "reach.tsv")
    pid = _patient(clinician)
    preview = _upload(clinician, pid, tmp_path / "reach.tsv", synthetic.marker_map,
                      preview="true")
    assert preview.status_code == 200, preview.text
    shown = preview.json()
    assert shown["id"] is None and len(shown["captured"]["t_s"]) == len(synthetic.q)
    assert shown["plan"]["validated_at_hz"] == 1000.0 and shown["rom"].startswith("the patient")
    assert shown["import"]["gaps"][7]["frames_filled"] == 20           # Pat:RS, 0.2 s
    assert clinician.get(f"/api/v1/patients/{pid}/exercises").json()["exercises"] == []

    saved = _upload(clinician, pid, tmp_path / "reach.tsv", synthetic.marker_map,
                    name="reach and back")
    assert saved.status_code == 201, saved.text
    exercise = saved.json()
    assert exercise["exercise"] == f"custom-{exercise['id']}" and exercise["version"] == 1
    assert exercise["source"]["file"] == "reach.tsv" and len(exercise["source"]["sha256"]) == 64
    listed = clinician.get(f"/api/v1/patients/{pid}/exercises").json()["exercises"]
    assert [e["id"] for e in listed] == [exercise["id"]]
    read = clinician.get(f"/api/v1/exercises/{exercise['id']}").json()
    assert read["marker_map"]["c7"] == "Pat:C7" and "[[keyframes]]" in read["toml"]

    reply = clinician.post(f"/api/v1/patients/{pid}/prescriptions",
                           json={"robot": "exo6", "exercise": exercise["exercise"],
                                 "repetitions": 1})
    assert reply.status_code == 201, reply.text
    rx = reply.json()
    assert rx["exercise"] == exercise["exercise"]
    sid = clinician.post(f"/api/v1/prescriptions/{rx['id']}/sessions",
                         json={"driver": "twin", "realtime": False}).json()["id"]
    deadline = time.monotonic() + 60
    while (session := clinician.get(f"/api/v1/sessions/{sid}").json())["status"] not in (
            "completed", "stopped", "aborted") and time.monotonic() < deadline:
        time.sleep(0.05)
    assert session["status"] == "completed", session["stop_reason"]
    lo, hi = session["metrics"]["rom_achieved_deg"]["shoulder_flexion"]
    assert 5 < lo < 15 and 35 < hi <= 90
    report = clinician.get(f"/api/v1/sessions/{sid}/report.pdf")
    assert report.status_code == 200 and report.content.startswith(b"%PDF")
    text = " ".join(page.extract_text() for page in PdfReader(io.BytesIO(report.content)).pages)
    assert "motion capture reach.tsv" in " ".join(text.split())


def test_a_capture_beyond_the_rom_is_refused_naming_joint_time_and_angle(clinician, tmp_path):
    synthetic = reach_recording(tmp_path / "reach.tsv")
    pid = _patient(clinician)
    assert clinician.put(f"/api/v1/patients/{pid}/rom", json={
        **ROM, "joints": {"shoulder_flexion": {"min_deg": 0, "max_deg": 30}}}).status_code == 200
    refused = _upload(clinician, pid, tmp_path / "reach.tsv", synthetic.marker_map)
    assert refused.status_code == 422
    body = refused.json()
    assert body["field"] == "shoulder_flexion" and body["value"] > 30 and body["t_s"] > 0
    fitted = _upload(clinician, pid, tmp_path / "reach.tsv", synthetic.marker_map,
                     fit_fraction="0.9")
    assert fitted.status_code == 201, fitted.text
    assert "fit: shoulder_flexion" in [f.split(" keyframes")[0] for f in fitted.json()["fit"]]
    stored = max(fitted.json()["keyframes"], key=lambda k: k["posture_deg"]["shoulder_flexion"])
    assert stored["posture_deg"]["shoulder_flexion"] <= 30 * (1 + 0.9) / 2 + 1e-6


def test_an_unknown_marker_label_is_422_naming_it(clinician, tmp_path):
    synthetic = reach_recording(tmp_path / "reach.tsv")
    pid = _patient(clinician)
    markers = {**synthetic.marker_map, "elbow_medial": "Pat:ME"}
    refused = _upload(clinician, pid, tmp_path / "reach.tsv", markers)
    assert refused.status_code == 422
    assert refused.json()["field"] == "marker.elbow_medial" and refused.json()["value"] == "Pat:ME"


def test_a_composed_exercise_is_planned_within_the_rom_saved_and_prescribed(clinician):
    pid = _patient(clinician)
    body = {"robot": "exo6", "name": "my reach", "keyframes": [
        {"name": "rest", "posture_deg": {"shoulder_flexion": 10, "elbow_flexion": 20},
         "move_s": 3, "stop": True},
        {"name": "reach", "posture_deg": {"shoulder_flexion": 60, "elbow_flexion": 40},
         "move_s": 4, "dwell_s": 1}]}
    reply = clinician.post(f"/api/v1/patients/{pid}/exercises", json=body)
    assert reply.status_code == 201, reply.text
    exercise = reply.json()
    assert exercise["source"]["kind"] == "composed" and exercise["plan"]["duration_s"] >= 8
    rx = clinician.post(f"/api/v1/patients/{pid}/prescriptions",
                        json={"robot": "exo6", "exercise": exercise["id"]})   # the id itself
    assert rx.status_code == 201, rx.text
    assert rx.json()["exercise"] == exercise["exercise"]
    other = clinician.post(f"/api/v1/patients/{_patient(clinician)}/prescriptions",
                           json={"robot": "exo6", "exercise": exercise["exercise"]})
    assert other.status_code == 422 and other.json()["field"] == "exercise"
    beyond = {**body, "keyframes": [body["keyframes"][0], {
        **body["keyframes"][1], "posture_deg": {"shoulder_flexion": 95}}]}
    refused = clinician.post(f"/api/v1/patients/{pid}/exercises", json=beyond)
    assert refused.status_code == 422 and refused.json()["field"] == "shoulder_flexion"
    bad = clinician.post(f"/api/v1/patients/{pid}/exercises", json={**body, "keyframes": [
        {"posture_deg": {"wrist_deviation": 5}, "move_s": 2}, body["keyframes"][1]]})
    assert bad.status_code == 422 and "wrist_deviation" in bad.text
