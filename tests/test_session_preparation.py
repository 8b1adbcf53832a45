"""One way to prepare a run (app/sessions/preparation.py): a session start over REST and
``rehab simulate --prescription`` prepare a stored prescription alike: the patient's body mass
and current ROM, the same refusal when the ROM has narrowed since prescribing."""

import json
import uuid

from app.cli import main
from app.sessions.preparation import Console, RunOptions, prepare_run
from app.storage import Storage
from tests.api_server import clinician, server  # noqa: F401  (fixtures)

ROM = {"robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 10, "max_deg": 100}}}


def _prescription(clinician) -> tuple[int, int]:
    pid = clinician.post("/api/v1/patients", json={
        "mrn": f"PR-{uuid.uuid4().hex[:10]}", "name": "Prepared Patient", "side": "right",
        "mass_kg": 62}).json()["id"]
    assert clinician.put(f"/api/v1/patients/{pid}/rom", json=ROM).status_code == 200
    reply = clinician.post(f"/api/v1/patients/{pid}/prescriptions", json={
        "robot": "exo6", "exercise": "elbow_flexion", "repetitions": 1, "duration_s": 4})
    assert reply.status_code == 201, reply.text
    return pid, reply.json()["id"]


def test_a_prepared_run_carries_the_patients_mass_rom_and_the_consoles_rates(server,
                                                                             clinician):
    _, rx = _prescription(clinician)
    storage = Storage(server.settings.db_path)
    db = storage.connect()
    prepared = prepare_run(db, rx, RunOptions(), Console.of(server.settings))
    db.close()
    assert prepared.arm == {"body_mass_kg": 62.0, "body_mass_source": "patient record"}
    assert prepared.driver.body_mass_kg == prepared.dry_run.body_mass_kg == 62.0
    assert prepared.plan.exercise == "elbow_flexion" and prepared.robot.id == "exo6"
    assert prepared.mode == "passive" and prepared.interaction is None
    assert prepared.record_every == round(server.settings.control_rate_hz
                                          / server.settings.record_rate_hz)
    request = prepared.request(7)
    assert request.session_id == 7 and request.limits is prepared.limits


def test_rest_and_simulate_refuse_a_prescription_the_current_rom_no_longer_holds(
        server, clinician, capsys):
    pid, rx = _prescription(clinician)
    code = main(["simulate", "--prescription", str(rx), "--db", str(server.settings.db_path),
                 "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert json.loads(out)["status"] == "completed"
    narrow = {**ROM, "joints": {"elbow_flexion": {"min_deg": 40, "max_deg": 70}}}
    assert clinician.put(f"/api/v1/patients/{pid}/rom", json=narrow).status_code == 200
    reply = clinician.post(f"/api/v1/prescriptions/{rx}/sessions",
                           json={"driver": "twin", "realtime": False})
    assert reply.status_code == 422, reply.text
    assert reply.json()["field"] == "elbow_flexion"
    code = main(["simulate", "--prescription", str(rx), "--db", str(server.settings.db_path)])
    _, err = capsys.readouterr()
    assert code == 2 and "elbow_flexion" in err, err


def test_simulate_needs_an_exercise_with_a_robot_or_a_prescription_alone(server, capsys):
    assert main(["simulate", "--robot", "exo6"]) == 2
    assert "exercise" in capsys.readouterr().err
    assert main(["simulate", "elbow_lift"]) == 2
    assert "--robot" in capsys.readouterr().err
    assert main(["simulate", "elbow_lift", "--prescription", "1", "--db",
                 str(server.settings.db_path)]) == 2
    assert "none with --prescription" in capsys.readouterr().err
