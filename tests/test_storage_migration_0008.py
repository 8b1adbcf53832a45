"""Migration 0008 converts a database made before stations, on each engine: existing sessions
and audit rows read station NULL (the one console's: its recovery still takes them), patients
start at revision 1, the audit log stays append-only; PostgreSQL gets its BRIN time index."""

import shutil

import pytest

from app.storage import Storage
from app.storage import patients, sessions
from app.storage.audit import list_audit, record_audit
from app.storage.schema import MIGRATIONS_DIR
from tests.storage_fixtures import ENGINES, engine_storage, session_in_first_schema


@pytest.fixture(params=ENGINES)
def before_0008(request, tmp_path) -> tuple[Storage, dict]:
    """A database as every migration before 0008 left it, with a running session and an audit
    row."""
    old = tmp_path / "migrations-before-0008"
    old.mkdir()
    for path in sorted(MIGRATIONS_DIR.glob("[0-9][0-9][0-9][0-9]_*.py")):
        if int(path.name[:4]) < 8:
            shutil.copy(path, old / path.name)
    storage = engine_storage(request, tmp_path, request.param, migrated=False)
    storage.migrate(directory=old)
    db = storage.connect()
    session = session_in_first_schema(db, mrn="OLD-1", status="running")
    db.execute("INSERT INTO audit_log (at, principal_kind, principal_name, action, method, "
               "path) VALUES ('t0', 'user', 'c', 'patient.create', 'POST', '/p')")
    if storage.engine == "sqlite":
        db.conn.commit()
    db.close()
    yield storage, session
    storage.close()


def test_existing_rows_convert_and_the_old_console_still_recovers_its_sessions(before_0008):
    storage, session = before_0008
    applied = storage.migrate()                 # 0008, then the later ones
    assert applied[0] == "0008_stations" and all(int(name[:4]) > 8 for name in applied[1:])
    db = storage.connect()
    [old] = list_audit(db)
    assert (old["action"], old["station"]) == ("patient.create", None)
    patient = patients.get_patient(db, session["patient_id"])
    assert patient["revision"] == 1
    assert sessions.get_session(db, session["id"])["station"] is None
    assert sessions.interrupt_running(db, station="any-station") == [session["id"]]
    with pytest.raises(Exception, match="append-only"):
        db.execute("UPDATE audit_log SET station = 'x'")
    record_audit(db, principal=None, action="a", method="M", path="/", station="ward-2")
    assert list_audit(db)[0]["station"] == "ward-2"
    indexes = (db.execute("SELECT indexname FROM pg_indexes WHERE tablename = 'sample_blocks'")
               if storage.engine == "postgresql" else
               db.execute("SELECT name FROM sqlite_master WHERE type = 'index' AND "
                          "tbl_name = 'sample_blocks'"))
    names = {r[0] for r in indexes.fetchall()}
    assert ("sample_blocks_time" in names) == (storage.engine == "postgresql")
    assert storage.migrate() == []
    db.close()
