"""What the session runtime stores: sessions, samples in whole batches, events, interruption."""

import math

import pytest

from app.exceptions import InvalidInput
from app.storage import NotFound
from app.storage import sessions
from tests.storage_fixtures import new_session


@pytest.fixture
def db(migrated_db):
    return migrated_db


@pytest.fixture
def session(db):
    return new_session(db)


def _row(k, value=0.1):
    return (k, k * 0.01, "run", [value] * 6, [value] * 6, [0.0] * 6, [0.0] * 6, [1.5] * 6,
            [0.2] * 6)


def test_a_new_session_is_pending_and_updates_take_objects_or_json_text(db, session):
    assert session["status"] == "pending" and session["realtime"] is True
    sessions.update_session(db, session["id"], status="running", started_at="2026-01-01T00:00Z",
                            dry_run='{"status": "completed"}')
    sessions.update_session(db, session["id"], status="completed", metrics={"rms_deg": 0.4})
    stored = sessions.get_session(db, session["id"])
    assert (stored["status"], stored["metrics"], stored["dry_run"]) == (
        "completed", {"rms_deg": 0.4}, {"status": "completed"})


@pytest.mark.parametrize("fields", [{"status": "flying"}, {"metrics": "not json"},
                                    {"patient_id": 2}])
def test_bad_updates_are_refused_and_change_nothing(db, session, fields):
    with pytest.raises((InvalidInput, ValueError)):
        sessions.update_session(db, session["id"], **fields)
    assert sessions.get_session(db, session["id"]) == session


def test_updating_an_unknown_session_is_not_found(db):
    with pytest.raises(NotFound):
        sessions.update_session(db, 12345, status="running")


def test_samples_come_back_in_order_in_si_units(db, session):
    sessions.append_samples(db, session["id"], [_row(k, 0.5) for k in range(2500)])
    rows = list(sessions.iter_samples(db, session["id"]))
    assert [r["k"] for r in rows] == list(range(2500))
    assert rows[7]["q"] == [0.5] * 6 and rows[7]["tau_motor"] == [1.5] * 6
    assert math.isclose(rows[7]["t_s"], 0.07)


def test_a_batch_overlapping_stored_samples_stores_nothing(db, session):
    sessions.append_samples(db, session["id"], [_row(0)])
    with pytest.raises(InvalidInput, match="samples.k"):
        sessions.append_samples(db, session["id"], [_row(1), _row(2), _row(0)])  # k=0 twice
    assert [r["k"] for r in sessions.iter_samples(db, session["id"])] == [0]


def test_non_finite_sample_values_come_back_as_null(db, session):
    row = list(_row(0))
    row[3] = [float("nan"), 0.1, 0.1, 0.1, float("inf"), 0.1]
    sessions.append_samples(db, session["id"], [tuple(row)])
    assert next(sessions.iter_samples(db, session["id"]))["q"][:5] == [None, 0.1, 0.1, 0.1, None]


def test_safety_events_are_kept_per_session(db, session):
    sessions.add_safety_event(db, session["id"], {"t_s": 1.25, "kind": "rom", "joint":
                                                  "elbow_flexion", "value": 1.9,
                                                  "limit_value": 1.8, "message": "over"})
    sessions.add_safety_event(db, session["id"], {"kind": "heartbeat", "value": float("nan")})
    events = sessions.safety_events(db, session["id"])
    assert [(e["kind"], e["joint"], e["value"]) for e in events] == [
        ("rom", "elbow_flexion", 1.9), ("heartbeat", None, None)]


def test_start_up_interrupts_running_and_pending_sessions_only(db, session):
    done = sessions.create_session(db, prescription_id=session["prescription_id"],
                                   patient_id=session["patient_id"], driver="twin",
                                   realtime=False, created_by="t")
    sessions.update_session(db, done["id"], status="completed")
    running = sessions.create_session(db, prescription_id=session["prescription_id"],
                                      patient_id=session["patient_id"], driver="twin",
                                      realtime=True, created_by="t")
    sessions.update_session(db, running["id"], status="running")
    assert sessions.interrupt_running(db, station="A") == [session["id"], running["id"]]
    statuses = {s["id"]: s["status"] for s in sessions.list_sessions(db)}
    assert statuses == {session["id"]: "interrupted", done["id"]: "completed",
                        running["id"]: "interrupted"}
    assert sessions.get_session(db, running["id"])["ended_at"] is not None
    assert sessions.interrupt_running(db, station="A") == []


def test_start_up_recovery_interrupts_only_its_own_stations_sessions(db, session):
    """``session`` was recorded before stations (station NULL): the file's one console's."""
    at = {}
    for station in ("A", "B"):
        at[station] = sessions.create_session(
            db, prescription_id=session["prescription_id"], patient_id=session["patient_id"],
            driver="twin", realtime=True, created_by="t", station=station)
        sessions.update_session(db, at[station]["id"], status="running")
    assert sessions.interrupt_running(db, station="B") == [session["id"], at["B"]["id"]]
    assert sessions.get_session(db, at["A"]["id"])["status"] == "running"
    assert sessions.get_session(db, at["B"]["id"])["station"] == "B"
    assert sessions.interrupt_running(db, station="A") == [at["A"]["id"]]
