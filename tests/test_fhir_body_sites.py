"""Every joint's range-of-motion Observation has its SNOMED CT body structure with the patient's
laterality: single-joint sessions of every joint of both robots (exo6: the shoulder's three
motions, elbow, forearm, wrist flexion; exo7: wrist deviation) run on the MuJoCo twin (fast
mode) for a right-armed patient (both robots are right-armed; the population of
tests/test_fhir_bulk_export.py has left ones), read back through /fhir and validated
(fhir.resources R4B)."""

from contextlib import closing

import pytest
from fhir.resources.R4B import get_fhir_model_class

from tests.api_server import client_for, seeded_server
from tests.report_sessions import run_session

SNOMED = "http://snomed.info/sct"
RIGHT = {"system": SNOMED, "code": "24028007", "display": "Right"}
# joint -> (robot, SNOMED body structure, its display) (app/fhir/codes.py gives the sources)
JOINTS = {"shoulder_abduction": ("exo6", "16982005", "Shoulder region structure"),
          "shoulder_flexion": ("exo6", "16982005", "Shoulder region structure"),
          "shoulder_rotation": ("exo6", "16982005", "Shoulder region structure"),
          "elbow_flexion": ("exo6", "16953009", "Elbow joint structure"),
          "forearm_rotation": ("exo6", "14975008", "Forearm structure"),
          "wrist_flexion": ("exo6", "74670003", "Wrist joint structure"),
          "wrist_deviation": ("exo7", "74670003", "Wrist joint structure")}
CAPS = {"max_velocity_deg_s": 60, "max_acceleration_deg_s2": 240}


def _device_rom(clinician, robot: str) -> dict:
    joints = clinician.get(f"/api/v1/robots/{robot}").json()["joints"]
    return {"robot": robot, **CAPS, "joints": {
        j["id"]: {"min_deg": j["min_deg"], "max_deg": j["max_deg"]} for j in joints}}


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    """(server, patient id, {joint: finished session id})."""
    server = seeded_server(tmp_path_factory.mktemp("body-sites"), start_controller=True)
    assert server.server.config.app.state.sessions.ready.wait(30), "no controller"
    try:
        with closing(client_for(server, "clinician")) as clinician:
            made = clinician.post("/api/v1/patients", json={
                "mrn": "BODY-SITES-1", "name": "Right Arm", "side": "right", "sex": "male",
                "mass_kg": 70, "upper_arm_m": 0.30, "forearm_m": 0.25, "hand_m": 0.08})
            assert made.status_code == 201, made.text
            pid = made.json()["id"]
            for robot in ("exo6", "exo7"):
                rom = clinician.put(f"/api/v1/patients/{pid}/rom",
                                    json=_device_rom(clinician, robot))
                assert rom.status_code == 200, rom.text
            by_joint = {}
            for joint, (robot, _, _) in JOINTS.items():
                rx = clinician.post(f"/api/v1/patients/{pid}/prescriptions", json={
                    "robot": robot, "exercise": joint, "repetitions": 1, "duration_s": 6,
                    "hold_s": 0.2})
                assert rx.status_code == 201, (joint, rx.text)
                session = run_session(clinician, rx.json()["id"], timeout_s=120)
                assert session["status"] == "completed", (joint, session["stop_reason"])
                by_joint[joint] = session["id"]
        yield server, pid, by_joint
    finally:
        server.stop()


def test_every_joint_has_its_snomed_body_structure_with_laterality(sessions):
    server, pid, by_joint = sessions
    with closing(client_for(server, "fhir_token")) as ehr:
        bundle = ehr.get("/fhir/Observation", params={"patient": pid, "_count": 1000}).json()
        assert ehr.get(f"/fhir/Patient/{pid}").json()["gender"] == "male"
    observations = [e["resource"] for e in bundle["entry"]]
    rom = {o["id"]: o for o in observations
           if any(c["code"] == "364564000" for c in o["code"]["coding"])}
    for joint, (_, code, display) in JOINTS.items():
        oid = f"{by_joint[joint]}-rom-{joint.replace('_', '-')}"
        assert oid in rom, (joint, sorted(rom))
        site = rom[oid]["bodySite"]
        assert site["coding"][0] == {"system": SNOMED, "code": code, "display": display}
        assert site["coding"][1] == {"system": SNOMED, "code": f"{code}:272741003=24028007",
                                     "display": f"{display}, right"}
        assert site["coding"][2]["code"] == joint
        assert site["extension"][0]["valueCodeableConcept"]["coding"] == [RIGHT]
        assert rom[oid]["valueRange"]["low"]["code"] == "deg"
        assert rom[oid]["method"]["coding"][0]["code"] == "robot-measured-passive"
        assert rom[oid]["category"][0]["coding"][0]["code"] == "exam"
    for observation in observations:              # the session-wide ones: hand or upper limb
        get_fhir_model_class("Observation").model_validate(observation)
        site = observation["bodySite"]
        assert site["coding"][0]["system"] == SNOMED
        assert site["coding"][1]["code"].endswith(":272741003=24028007")
        assert site["extension"][0]["valueCodeableConcept"]["coding"] == [RIGHT]
