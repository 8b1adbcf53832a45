"""Migration 0011 converts a database made before ROM kinds, on each engine: every existing ROM
version reads passive (the one that bounded motion), versions stay never-updated, a new version
of either kind takes the next number, and a proposal is stored apart until it is confirmed."""

import pytest

from app.exceptions import Conflict, InvalidInput
from app.storage import Storage
from app.storage import patients, rom_proposals
from tests.storage_fixtures import ENGINES, session_in_first_schema, storage_before


@pytest.fixture(params=ENGINES)
def before_0011(request, tmp_path) -> tuple[Storage, dict]:
    storage = storage_before(request, tmp_path, request.param, 11)
    db = storage.connect()
    session = session_in_first_schema(db, mrn="OLD-9")
    if storage.engine == "sqlite":
        db.conn.commit()
    db.close()
    yield storage, session
    storage.close()


def test_existing_rom_versions_read_passive_and_kinds_share_the_version_count(before_0011):
    storage, session = before_0011
    assert storage.migrate()[0] == "0011_rom_kinds"    # and every migration after it
    db = storage.connect()
    pid = session["patient_id"]
    [old] = patients.rom_history(db, pid)
    assert (old["kind"], old["version"]) == ("passive", 1)
    with pytest.raises(Exception, match="versioned"):
        db.execute("UPDATE rom_profiles SET kind = 'active'")
    active = patients.add_rom_version(db, pid, robot="exo6", kind="active", joints={},
                                      max_velocity_deg_s=20, max_acceleration_deg_s2=40,
                                      created_by="t")
    assert active["version"] == 2
    assert patients.current_rom(db, pid, "exo6")["id"] == old["id"]        # passive by default
    assert patients.current_rom(db, pid, "exo6", "active")["id"] == active["id"]
    with pytest.raises(InvalidInput, match="kind"):
        patients.current_rom(db, pid, "exo6", "both")
    proposal = rom_proposals.create_proposal(
        db, pid, robot="exo6", kind="active", source="reached", document={
            "robot": "exo6", "joints": {"elbow_flexion": {"min_deg": 20, "max_deg": 80}},
            "max_velocity_deg_s": 20, "max_acceleration_deg_s2": 40}, reached={}, created_by="t")
    assert proposal["rom_profile_id"] is None
    assert len(patients.rom_history(db, pid)) == 2                       # stored, not applied
    confirmed, saved = rom_proposals.confirm_proposal(db, pid, proposal["id"], confirmed_by="c")
    assert (saved["kind"], saved["version"]) == ("active", 3)
    assert confirmed["rom_profile_id"] == saved["id"] and confirmed["confirmed_by"] == "c"
    with pytest.raises(Conflict, match="confirmed already"):
        rom_proposals.confirm_proposal(db, pid, proposal["id"], confirmed_by="c")
