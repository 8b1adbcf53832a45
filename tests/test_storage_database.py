"""The SQLite file: pragmas on every connection, idempotent migrations, foreign keys enforced."""

import sqlite3
import threading

import pytest

from app.exceptions import ModelFileError
from app.storage import Storage, write_transaction
from app.storage.schema import MIGRATIONS_DIR, migration_set


@pytest.fixture
def storage(sqlite_storage):
    return sqlite_storage


def _shipped() -> list[str]:
    """Every migration of the repository, in order."""
    return sorted(path.stem for path in MIGRATIONS_DIR.glob("[0-9][0-9][0-9][0-9]_*.py"))


def _pragmas(db) -> tuple:
    return tuple(db.execute(f"PRAGMA {name}").fetchone()[0]
                 for name in ("foreign_keys", "synchronous", "journal_mode"))


def test_every_connection_has_foreign_keys_full_sync_and_wal(storage):
    connections = [storage.connect() for _ in range(3)]
    seen = []
    thread = threading.Thread(target=lambda: seen.append(_pragmas(storage.thread_db())))
    thread.start()
    thread.join()
    assert [_pragmas(db) for db in connections] + seen == [(1, 2, "wal")] * 4


def test_thread_db_is_one_connection_per_thread(storage):
    here = storage.thread_db()
    other = []
    thread = threading.Thread(target=lambda: other.append(storage.thread_db()))
    thread.start()
    thread.join()
    assert storage.thread_db() is here and other[0] is not here


def test_migrating_twice_applies_nothing_the_second_time(storage):
    db = storage.connect()
    schema = db.execute("SELECT sql FROM sqlite_master ORDER BY name").fetchall()
    assert storage.migrate() == []
    assert db.execute("SELECT sql FROM sqlite_master ORDER BY name").fetchall() == schema
    assert [r[0] for r in db.execute("SELECT name FROM _sqlite_migrations")] == _shipped()


def test_a_fresh_file_gets_every_table(tmp_path):
    storage = Storage(tmp_path / "sub" / "fresh.db")
    assert storage.migrate() == _shipped() and _shipped()[0] == "0001_initial"
    tables = set(storage.connect().table_names())
    assert {"users", "api_tokens", "web_sessions", "patients", "rom_profiles", "prescriptions",
            "sessions", "sample_blocks", "safety_events", "audit_log"} <= tables


def test_a_failing_migration_leaves_nothing_and_stays_pending(tmp_path):
    directory = tmp_path / "migrations"
    directory.mkdir()
    (directory / "0001_good.py").write_text("def migrate(db):\n    db.execute('CREATE TABLE a (x)')\n")
    (directory / "0002_bad.py").write_text("def migrate(db):\n    db.execute('CREATE TABLE b (x)')\n"
                                           "    raise RuntimeError('half-way')\n")
    migrations = migration_set(directory)
    db = Storage(tmp_path / "m.db").connect()
    with pytest.raises(RuntimeError):
        migrations.apply(db)
    assert set(db.table_names()) == {"a", "_sqlite_migrations"}
    assert [m.name for m in migrations.pending(db)] == ["0002_bad"]


def test_migration_numbers_must_be_unique(tmp_path):
    directory = tmp_path / "twice"
    directory.mkdir()
    for name in ("0001_a.py", "0002_b.py", "0002_c.py"):
        (directory / name).write_text("def migrate(db):\n    pass\n")
    with pytest.raises(ModelFileError, match="each number once"):
        migration_set(directory)


@pytest.mark.parametrize("sql, params", [
    ("INSERT INTO rom_profiles (patient_id, robot, version, joints, max_velocity_deg_s, "
     "max_acceleration_deg_s2, created_by, created_at) VALUES (999, 'exo6', 1, '{}', 20, 40, "
     "'t', 'now')", ()),
    ("INSERT INTO sessions (prescription_id, patient_id, driver, realtime, status, created_by, "
     "created_at) VALUES (999, 999, 'twin', 1, 'pending', 't', 'now')", ()),
    ("INSERT INTO sample_blocks (session_id, k0, n, dof, t0_s, t1_s, channels, phases, t_s, "
     "phase, data) VALUES (999, 0, 1, 1, 0, 0, '[]', '[]', x'', x'', x'')", ()),
    ("INSERT INTO web_sessions (cookie_hash, user_id, csrf_token, created_at, last_seen_unix) "
     "VALUES ('h', 999, 'c', 'now', 0)", ()),
])
def test_foreign_keys_refuse_rows_pointing_nowhere(storage, sql, params):
    db = storage.connect()
    with pytest.raises(sqlite3.IntegrityError, match="FOREIGN KEY"):
        db.execute(sql, params)


def test_write_transaction_rolls_back_everything_on_error(storage):
    db = storage.connect()
    with pytest.raises(ZeroDivisionError):
        with write_transaction(db):
            db.execute("INSERT INTO patients (mrn, name, side, created_at, updated_at) "
                       "VALUES ('M1', 'A', 'left', 'now', 'now')")
            raise ZeroDivisionError("half-way")
    assert db.execute("SELECT count(*) FROM patients").fetchone()[0] == 0
    assert not db.conn.in_transaction
