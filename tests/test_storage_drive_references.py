"""Drive references on each engine (a SQLite file, a PostgreSQL database of the test cluster):
rows are appended per station and axis, an axis reads as its newest row, stations and robots
are kept apart, and a referenced row without its method or offset is refused by the schema."""

import pytest

from app.storage import write_transaction
from app.storage import drive_references as store
from tests.storage_fixtures import migrated_db, migrated_storage  # noqa: F401


def _referenced(db, station, joint, offset, *, robot="exo6", node_id=4, at="2026-12-22T08:00"):
    with write_transaction(db):
        return store.record_reference(db, station=station, robot=robot, joint=joint,
                                      node_id=node_id, referenced=True, method="confirmed_pose",
                                      q_ref_rad=-1.5, zero_offset_counts=offset,
                                      power_marker=123_456_789, by_whom="user:clinician", at=at)


def test_an_axis_reads_as_its_newest_row_per_station_and_robot(migrated_db):
    db = migrated_db
    _referenced(db, "ward-3", "elbow_flexion", 1000)
    _referenced(db, "ward-3", "elbow_flexion", 2 ** 40, at="2026-12-22T09:00")   # 64-bit
    _referenced(db, "ward-3", "wrist_flexion", -5, node_id=6)
    _referenced(db, "ward-4", "elbow_flexion", 7)
    _referenced(db, "ward-3", "elbow_flexion", 9, robot="exo7")
    rows = store.current_references(db, station="ward-3", robot="exo6")
    assert [(r["joint"], r["zero_offset_counts"], r["at"], r["referenced"]) for r in rows] == [
        ("elbow_flexion", 2 ** 40, "2026-12-22T09:00", True),
        ("wrist_flexion", -5, "2026-12-22T08:00", True)]
    assert rows[0]["method"] == "confirmed_pose" and rows[0]["by_whom"] == "user:clinician"
    assert rows[0]["power_marker"] == 123_456_789 and rows[0]["q_ref_rad"] == -1.5
    assert len(store.current_references(db, station="ward-3")) == 3      # both robots
    with write_transaction(db):
        store.record_reference(db, station="ward-3", robot="exo6", joint="elbow_flexion",
                               node_id=4, referenced=False,
                               reason="the drive lost power since the reference")
    lost = store.current_references(db, station="ward-3", robot="exo6")[0]
    assert (lost["referenced"], lost["method"], lost["zero_offset_counts"]) == (False, None, None)
    assert "lost power" in lost["reason"]
    assert store.current_references(db, station="ward-4")[0]["zero_offset_counts"] == 7


def test_a_referenced_row_needs_its_method_and_offset(migrated_db, migrated_storage):
    with pytest.raises(ValueError, match="method: got 'guess'; allowed: confirmed_pose, homing"):
        store.record_reference(migrated_db, station="s", robot="exo6", joint="elbow_flexion",
                               node_id=4, referenced=True, method="guess",
                               zero_offset_counts=1)
    with pytest.raises(Exception, match="(?i)check"):
        with write_transaction(migrated_db):
            migrated_db.execute(
                "INSERT INTO drive_references (station, robot, joint, node_id, referenced, "
                "method, at) VALUES ('s', 'exo6', 'elbow_flexion', 4, 1, 'homing', 't')")
    assert store.current_references(migrated_db, station="s") == []
