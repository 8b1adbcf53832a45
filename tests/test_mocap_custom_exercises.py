"""Custom exercises: stored as immutable versions (migration 0006), planned like a template
through the one limit checker, exported in the templates' TOML shape."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest

from app.kinematics import load_robot
from app.mocap import import_motion, synthetic_recording, touch_abdomen_back_q, write_c3d
from app.mocap.custom_exercise import template_from_record, template_toml
from app.prescribing import plan_from_record, plan_record
from app.storage import patients, write_transaction
from app.storage.custom_exercises import (create_custom_exercise, custom_exercise_id,
                                          require_custom_exercise)
from app.trajectory import exercise_templates, plan_exercise
from tests.storage_fixtures import migrated_db, migrated_storage  # noqa: F401


@pytest.fixture(scope="module")
def captured(tmp_path_factory):
    robot = load_robot("exo7")
    synthetic = synthetic_recording(robot, touch_abdomen_back_q(robot), 100.0,
                                    prefix="Subject:", noise_m=0.0005)
    path = tmp_path_factory.mktemp("mocap") / "touch.c3d"
    write_c3d(synthetic.recording, path)
    return import_motion(path, robot, synthetic.marker_map)


def test_a_saved_custom_exercise_is_a_new_immutable_version(migrated_db, captured):
    db = migrated_db
    patient = patients.create_patient(db, {"mrn": "M-1", "name": "Kim", "side": "right"})
    with write_transaction(db):
        first = create_custom_exercise(db, patient_id=patient["id"], created_by="t",
                                       **captured.exercise_record("touch"))
        second = create_custom_exercise(db, patient_id=patient["id"], created_by="t",
                                        **captured.exercise_record("touch"))
    assert (first["version"], second["version"]) == (1, 2)
    stored = require_custom_exercise(db, first["id"])
    assert stored["source_sha256"] == captured.sha256 and stored["marker_map"]["c7"] == \
        "Subject:C7"
    assert len(stored["captured"]["t_s"]) == captured.recording.frames
    for sql in ("UPDATE custom_exercises SET name = 'x'", "DELETE FROM custom_exercises"):
        with pytest.raises(sqlite3.IntegrityError, match="immutable"):
            db.execute(sql)
    assert custom_exercise_id(f"custom-{first['id']}") == first["id"] == custom_exercise_id(
        str(first["id"]))
    assert custom_exercise_id("elbow_lift") is None


def test_a_custom_exercise_is_prescribed_like_a_template_and_remade_exactly(migrated_db,
                                                                            captured):
    db = migrated_db
    patient = patients.create_patient(db, {"mrn": "M-2", "name": "Lee", "side": "right"})
    rom_row = patients.add_rom_version(db, patient["id"], robot="exo7", joints={},
                                       max_velocity_deg_s=30, max_acceleration_deg_s2=60,
                                       created_by="t")
    with write_transaction(db):
        saved = create_custom_exercise(db, patient_id=patient["id"], created_by="t",
                                       **captured.exercise_record("touch"))
    template = template_from_record(saved)
    record = plan_record(robot_id="exo7", exercise=template.id, segments_m={}, rom_row=rom_row,
                         options={"repetitions": 2}, template=template)
    record["id"] = 1
    plan = plan_from_record(record)
    assert plan.exercise == f"custom-{saved['id']}" and plan.parameters["repetitions"] == 2
    anatomical = np.degrees(load_robot("exo7").anatomical_from_q(plan.sample(1000.0).q))
    lo = [j.min_deg for j in load_robot("exo7").model.joints]
    hi = [j.max_deg for j in load_robot("exo7").model.joints]
    assert np.all(anatomical >= np.array(lo) - 1e-6) and np.all(anatomical <= np.array(hi) + 1e-6)
    # Templates keep working unchanged beside it.
    assert plan_exercise(load_robot("exo7"), "elbow_lift").exercise == "elbow_lift"


def test_a_custom_exercise_exports_in_the_shipped_templates_toml_shape(tmp_path, captured):
    record = {"id": 5, "patient_id": 3, "name": "touch", "version": 1, "robot": "exo7",
              "source_kind": "c3d", "source_name": "touch.c3d", "source_sha256": captured.sha256,
              "keyframes": captured.keyframes}
    template = template_from_record(record)
    (tmp_path / "custom.toml").write_text(template_toml(template))
    loaded = exercise_templates(tmp_path)["custom-5"]
    assert [k.posture_deg for k in loaded.keyframes] == [k.posture_deg for k in
                                                         template.keyframes]
    assert loaded.defaults == pytest.approx(template.defaults)


def test_the_cli_plans_within_the_patients_rom_and_saves_the_custom_exercise(tmp_path, capsys):
    import json

    from app.cli import main
    from app.storage import Storage
    from app.storage.custom_exercises import list_custom_exercises
    robot = load_robot("exo6")
    synthetic = synthetic_recording(robot, touch_abdomen_back_q(robot), 100.0, prefix="S:",
                                    noise_m=0.0005)
    path = tmp_path / "touch.c3d"
    write_c3d(synthetic.recording, path)
    storage = Storage(tmp_path / "console.db")
    storage.migrate()
    db = storage.connect()
    with write_transaction(db):
        patient = patients.create_patient(db, {"mrn": "CLI-1", "name": "Ash", "side": "right"})
        patients.add_rom_version(db, patient["id"], robot="exo6",
                                 joints={"shoulder_abduction": {"min_deg": 0, "max_deg": 90}},
                                 max_velocity_deg_s=30, max_acceleration_deg_s2=60,
                                 created_by="t")
    markers = [x for r, label in synthetic.marker_map.items() for x in ("--marker", f"{r}={label}")]
    base = ["mocap", "import", str(path), "--robot", "exo6", "--patient", str(patient["id"]),
            "--db", str(tmp_path / "console.db"), "--json", *markers]
    assert main(base) == 2                         # abduction reaches 115 deg, ROM 0..90
    assert "shoulder_abduction" in capsys.readouterr().err
    assert main(base + ["--fit-fraction", "0.9", "--name", "touch"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["saved"]["exercise"] == f"custom-{data['saved']['id']}"
    assert data["plan"]["validation"]["anatomical_max_deg"][0] <= 90 + 1e-6
    assert [e["name"] for e in list_custom_exercises(db, patient_id=patient["id"])] == ["touch"]
