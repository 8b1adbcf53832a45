"""A ROM proposal and a demonstration from a session's stored samples, on a real server with its
controller and the twin (SQLite): a passive session's motion phase is the assessment (the
reached range is the range the twin's arm was moved through) and the demonstration."""

from tests.api_server import clinician, new_patient, server, wait_for_session  # noqa: F401

ROM = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 20, "max_deg": 80}},
       "max_velocity_deg_s": 30, "max_acceleration_deg_s2": 60}


def test_a_session_proposes_its_reached_range_and_becomes_a_demonstrated_exercise(clinician):
    pid = new_patient(clinician, "SESS")
    assert clinician.put(f"/api/v1/patients/{pid}/rom", json=ROM).status_code == 200
    rx = clinician.post(f"/api/v1/patients/{pid}/prescriptions", json={
        "robot": "exo6", "exercise": "elbow_flexion", "repetitions": 1, "duration_s": 4})
    assert rx.status_code == 201, rx.text
    sid = clinician.post(f"/api/v1/prescriptions/{rx.json()['id']}/sessions",
                         json={"driver": "twin", "realtime": False}).json()["id"]
    session = wait_for_session(clinician, sid, ("completed", "stopped", "aborted"))
    assert session["status"] == "completed", session["stop_reason"]
    lo, hi = session["metrics"]["rom_achieved_deg"]["elbow_flexion"]

    reply = clinician.post(f"/api/v1/patients/{pid}/rom/proposals",
                           json={"robot": "exo6", "kind": "passive", "session_id": sid})
    assert reply.status_code == 201, reply.text
    proposal = reply.json()
    assert proposal["source"] == "session" and proposal["session_id"] == sid
    elbow = proposal["joints"]["elbow_flexion"]
    assert elbow["assessed"]
    assert abs(elbow["reached_min_deg"] - lo) <= 0.5 and abs(elbow["reached_max_deg"] - hi) <= 0.5
    assert elbow["at_wall"] == (lo - 20 <= 1.0 or 80 - hi <= 1.0)
    assert clinician.get(f"/api/v1/patients/{pid}/rom").json()["version"] == 1   # not applied

    shown = clinician.post(f"/api/v1/patients/{pid}/exercises/demonstrations",
                           json={"robot": "exo6", "name": "from the session",
                                 "session_id": sid})
    assert shown.status_code == 201, shown.text
    exercise = shown.json()
    assert exercise["source"] == {"kind": "demonstration", "file": f"session {sid}",
                                  "sha256": None}
    reached = [k["posture_deg"]["elbow_flexion"] for k in exercise["keyframes"]]
    assert abs(max(reached) - min(hi, 80)) <= 2.0 and abs(min(reached) - max(lo, 20)) <= 2.0

    other = new_patient(clinician, "SESS")
    clinician.put(f"/api/v1/patients/{other}/rom", json=ROM)
    refused = clinician.post(f"/api/v1/patients/{other}/rom/proposals",
                             json={"robot": "exo6", "kind": "passive", "session_id": sid})
    assert refused.status_code == 422 and refused.json()["field"] == "session_id"
