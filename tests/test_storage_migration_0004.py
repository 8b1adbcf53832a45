"""Migration 0004 converts a database made before it: patients keep every field and read
``sex`` as not recorded, the SMART and Bulk Data tables appear empty, and the new column only
takes the four FHIR gender codes."""

import shutil
import sqlite3

import pytest

from app.storage import Storage
from app.storage import patients as patient_store
from app.storage.schema import MIGRATIONS_DIR, migration_set


@pytest.fixture
def database_before_0004(tmp_path):
    """A console database as 0001 to 0003 left it, with a patient in it."""
    old = tmp_path / "migrations-0003"
    old.mkdir()
    for path in sorted(MIGRATIONS_DIR.glob("000[123]_*.py")):
        shutil.copy(path, old / path.name)
    storage = Storage(tmp_path / "console.db")
    db = storage.connect()
    migration_set(old).apply(db)
    db.execute("INSERT INTO patients (mrn, name, side, birth_date, created_at, updated_at) "
               "VALUES ('OLD-1', 'Old Patient', 'left', '1950-02-03', 't0', 't0')")
    db.conn.commit()
    assert "sex" not in {c.name for c in db["patients"].columns}
    db.close()
    return storage


def test_an_existing_database_converts_and_keeps_its_patients(database_before_0004):
    applied = database_before_0004.migrate()
    assert applied[0] == "0004_fhir_clients_exports_and_sex"      # and any later ones
    db = database_before_0004.connect()
    [patient] = patient_store.list_patients(db)[0]
    assert (patient["mrn"], patient["side"], patient["birth_date"]) == ("OLD-1", "left",
                                                                        "1950-02-03")
    assert patient["sex"] is None
    assert {"fhir_clients", "fhir_access_tokens", "fhir_assertion_jtis", "fhir_exports"} <= \
        set(db.table_names())
    assert patient_store.update_patient(db, patient["id"], {"sex": "female"})["sex"] == "female"
    with pytest.raises(sqlite3.IntegrityError, match="CHECK"):
        db.execute("UPDATE patients SET sex = 'f' WHERE id = ?", (patient["id"],))
    assert database_before_0004.migrate() == []            # applying again does nothing
