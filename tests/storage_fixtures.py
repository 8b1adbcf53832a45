"""Storage fixtures: a migrated database on each engine (a SQLite file; a PostgreSQL database
of the session's throw-away cluster), and a stored session with all it points to."""

import shutil

import pytest

from app.storage import Storage
from app.storage import patients, prescriptions, sessions
from app.storage.schema import MIGRATIONS_DIR

ENGINES = ("sqlite", "postgresql")


def storage_before(request, tmp_path, engine: str, number: int) -> Storage:
    """A new database on ``engine`` as every migration before ``number`` left it."""
    old = tmp_path / f"migrations-before-{number:04d}"
    old.mkdir()
    for path in sorted(MIGRATIONS_DIR.glob("[0-9][0-9][0-9][0-9]_*.py")):
        if int(path.name[:4]) < number:
            shutil.copy(path, old / path.name)
    storage = engine_storage(request, tmp_path, engine, migrated=False)
    storage.migrate(directory=old)
    return storage


def engine_storage(request, tmp_path, engine: str, *, migrated: bool = True) -> Storage:
    """A new database on ``engine``."""
    if engine == "sqlite":
        storage = Storage(tmp_path / "console.db")
        if migrated:
            storage.migrate()
        return storage
    cluster = request.getfixturevalue("postgres_cluster")
    return Storage(cluster.new_database(migrated=migrated))


@pytest.fixture(params=ENGINES)
def migrated_storage(request, tmp_path) -> Storage:
    storage = engine_storage(request, tmp_path, request.param)
    yield storage
    storage.close()


@pytest.fixture
def sqlite_storage(tmp_path) -> Storage:
    """A migrated SQLite file (for what only SQLite has: pragmas, WAL)."""
    storage = Storage(tmp_path / "console.db")
    storage.migrate()
    return storage


@pytest.fixture
def migrated_db(migrated_storage):
    db = migrated_storage.connect()
    yield db
    db.close()


def new_session(db, *, mrn: str = "S-1") -> dict:
    """A pending session of an elbow-lift prescription for a new patient (placeholder plan)."""
    patient = patients.create_patient(db, {"mrn": mrn, "name": "Sam", "side": "left"})
    rom = patients.add_rom_version(db, patient["id"], robot="exo6", joints={},
                                   max_velocity_deg_s=20, max_acceleration_deg_s2=40,
                                   created_by="t")
    prescription = prescriptions.create_prescription(
        db, patient_id=patient["id"], robot="exo6", exercise="elbow_lift", parameters={},
        rom_profile_id=rom["id"], rom={}, segments_m={}, plan={}, notes=None, created_by="t")
    return sessions.create_session(db, prescription_id=prescription["id"],
                                   patient_id=patient["id"], driver="twin", realtime=True,
                                   created_by="user:c")


def session_in_first_schema(db, *, mrn: str = "S-1", status: str = "pending") -> dict:
    """A session of a new patient written with 0001's columns only (for a database migrated
    part-way, which the storage functions of today cannot write): ``{"id", "patient_id",
    "prescription_id"}``."""
    def add(table: str, row: dict) -> int:
        cursor = db.execute(f"INSERT INTO {table} ({', '.join(row)}) VALUES "
                            f"({', '.join('?' for _ in row)})", tuple(row.values()))
        return cursor.lastrowid
    pid = add("patients", {"mrn": mrn, "name": "Sam", "side": "left", "created_at": "t0",
                           "updated_at": "t0"})
    rom = add("rom_profiles", {"patient_id": pid, "robot": "exo6", "version": 1, "joints": "{}",
                               "max_velocity_deg_s": 20, "max_acceleration_deg_s2": 40,
                               "created_by": "t", "created_at": "t0"})
    rx = add("prescriptions", {"patient_id": pid, "robot": "exo6", "exercise": "elbow_lift",
                               "parameters": "{}", "rom_profile_id": rom, "rom": "{}",
                               "segments_m": "{}", "plan": "{}", "created_by": "t",
                               "created_at": "t0"})
    sid = add("sessions", {"prescription_id": rx, "patient_id": pid, "driver": "twin",
                           "realtime": 1, "status": status, "created_by": "t",
                           "created_at": "t0"})
    if getattr(db, "dialect", "sqlite") == "sqlite":
        db.conn.commit()
    return {"id": sid, "patient_id": pid, "prescription_id": rx}
