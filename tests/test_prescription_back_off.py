"""The spasm back-off, configurable per prescription (off by default): stored with it on each
engine, refused out of bounds naming the field, carried to the session, and run by the controller
process's worker after a resistance stop (recorded as phase back_off); a prescription saved
before migration 0009 reads as off."""

import uuid

import pytest

from app.control.braking import BackOff
from app.control.motion_source import PlannedMotion
from app.kinematics import load_robot
from app.safety import limits_for
from app.safety.interaction import interaction_limits_nm
from app.sessions.runs import DriverSpec, RunRequest
from app.storage import prescriptions
from app.trajectory import RomProfile, plan_exercise
from tests.api_server import clinician, server, wait_for_session  # noqa: F401  (fixtures)
from tests.storage_fixtures import ENGINES, session_in_first_schema, storage_before
from tests.test_sessions_no_lost_stop import _finish, _worker

ROBOT = load_robot("exo6")


def _patient(client) -> int:
    pid = client.post("/api/v1/patients", json={"mrn": f"BO-{uuid.uuid4().hex[:10]}",
                                                "name": "Back Off", "side": "right"}).json()["id"]
    assert client.put(f"/api/v1/patients/{pid}/rom", json={"robot": "exo6"}).status_code == 200
    return pid


def _prescribe(client, pid, **fields):
    return client.post(f"/api/v1/patients/{pid}/prescriptions", json={
        "robot": "exo6", "exercise": "elbow_flexion", "repetitions": 1, "duration_s": 2,
        **fields})


def test_a_prescription_keeps_its_back_off_and_has_none_by_default(api):
    client = api["clinician"]
    pid = _patient(client)
    given = _prescribe(client, pid, back_off={"distance_deg": 4})
    assert given.status_code == 201, given.text
    assert given.json()["back_off"] == {"distance_deg": 4.0, "speed_fraction": 0.25}
    read = api["viewer"].get(f"/api/v1/prescriptions/{given.json()['id']}").json()
    assert read["back_off"] == {"distance_deg": 4.0, "speed_fraction": 0.25}
    plain = _prescribe(client, pid)
    assert plain.status_code == 201 and plain.json()["back_off"] is None
    listed = api["viewer"].get(f"/api/v1/patients/{pid}/prescriptions").json()["prescriptions"]
    assert [p["back_off"] for p in listed] == [None, {"distance_deg": 4.0,
                                                      "speed_fraction": 0.25}]


@pytest.mark.parametrize("back_off,field", [
    ({"distance_deg": 25}, "back_off.distance_deg"),
    ({"distance_deg": 0}, "back_off.distance_deg"),
    ({"distance_deg": 5, "speed_fraction": 1.5}, "back_off.speed_fraction"),
    ({"distance_deg": 5, "speed_fraction": 0}, "back_off.speed_fraction"),
    ({"speed_fraction": 0.5}, "back_off.distance_deg"),
])
def test_a_back_off_out_of_bounds_is_422_naming_the_field(api, back_off, field):
    reply = _prescribe(api["clinician"], _patient(api["clinician"]), back_off=back_off)
    assert reply.status_code == 422, reply.text
    body = reply.json()
    assert body["field"] == field and body["allowed"]


def test_a_session_carries_its_prescriptions_back_off(clinician):  # noqa: F811
    pid = _patient(clinician)
    for back_off in ({"distance_deg": 3, "speed_fraction": 0.5}, None):
        rx = _prescribe(clinician, pid, **({} if back_off is None else {"back_off": back_off}))
        sid = clinician.post(f"/api/v1/prescriptions/{rx.json()['id']}/sessions",
                             json={"driver": "twin", "realtime": False}).json()["id"]
        session = wait_for_session(clinician, sid, ("completed", "stopped", "aborted"))
        assert session["status"] == "completed", session["stop_reason"]
        expected = None if back_off is None else {"distance_deg": 3.0, "speed_fraction": 0.5}
        assert session["metrics"]["back_off"] == expected


def _spastic_run(sid, back_off):
    rom = RomProfile.for_robot(ROBOT)
    plan = plan_exercise(ROBOT, "elbow_lift", rom=rom)
    limits = limits_for(ROBOT, rom, interaction_max_nm=interaction_limits_nm(ROBOT.joint_names))
    twin = DriverSpec(kind="twin", robot_id="exo6", realtime=False, patient_model="spastic")
    return RunRequest(session_id=sid, motion=PlannedMotion(plan.trajectory, 0.001),
                      limits=limits, driver=twin, dry_run=None, record_every=10,
                      back_off=back_off)


def _phases(events, sid) -> list[str]:
    return [name for m in events.items if m.kind == "samples" and m.session_id == sid
            for name in m.block.phase_names()]


def test_the_controller_process_backs_off_after_a_resistance_stop_when_prescribed():
    worker, events, serving, beating = _worker()
    serving.start()
    worker.handle(("run", _spastic_run(1, BackOff(distance_deg=4.0, speed_fraction=0.25))))
    done = events.done(1)
    assert done["status"] == "aborted" and "interaction" in done["stop_reason"], done
    phases = _phases(events, 1)
    assert "back_off" in phases and phases[-1] == "back_off"
    assert phases.index("back_off") > phases.index("stop")          # after the stop's rest
    worker.handle(("resume", 1))
    worker.handle(("run", _spastic_run(2, None)))                   # off: the arm holds
    done = events.done(2)
    assert done["status"] == "aborted" and "interaction" in done["stop_reason"], done
    assert "stop" in _phases(events, 2) and "back_off" not in _phases(events, 2)
    _finish(worker, serving, beating)


@pytest.mark.parametrize("engine", ENGINES)
def test_a_prescription_saved_before_0009_reads_as_off(request, tmp_path, engine):
    storage = storage_before(request, tmp_path, engine, 9)
    db = storage.connect()
    session = session_in_first_schema(db, mrn="OLD-BO")
    if storage.engine == "sqlite":
        db.conn.commit()
    db.close()
    assert storage.migrate()[0] == "0009_prescription_back_off"    # and every one after it
    db = storage.connect()
    assert prescriptions.get_prescription(db, session["prescription_id"])["back_off"] is None
    db.close()
    storage.close()
