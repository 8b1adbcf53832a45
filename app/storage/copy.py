"""``rehab db copy``: a station's history from one database into another (a SQLite console's
file into the shared PostgreSQL store), in one transaction of the target: all or nothing.

Every row gets a new id in the target and every reference follows it (``TABLES`` lists each
table's references). Samples, report PDFs and JSON documents are copied as stored, byte for
byte. The audit log is copied whole, in order, with its times and principals; its ``before`` /
``after`` documents keep the ids they were written with, so the copy appends one audit row
(``database.copy``) holding the id maps that translate them. Sessions and audit rows recorded
before stations (station NULL) get the ``station`` given.

Accounts are shared: a user whose name the target already has, a token or FHIR client it
already holds, is not copied again (counted as ``skipped``). A patient whose MRN the target
already has stops the copy before anything is written: two records of one patient need a
clinician's merge, not a silent one. Not copied, being short-lived: web sessions (sign in
again), FHIR access tokens and assertion ids, Bulk Data export jobs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from app.exceptions import InvalidInput
from app.storage.audit import record_audit
from app.storage.custom_exercises import CUSTOM_PREFIX, custom_exercise_id
from app.storage.database import write_transaction
from app.storage.records import insert


@dataclass(frozen=True)
class Table:
    """A table to copy: its key (``id``: new ids; None: keyed by a reference), references
    ``{column: table}``, and the column that names an existing row of the same thing."""

    name: str
    key: str | None = "id"
    references: dict[str, str] = field(default_factory=dict)
    same_as: str | None = None


TABLES = (                                                   # references before referrers
    Table("users", same_as="username"),
    Table("api_tokens", same_as="token_hash"),
    Table("fhir_clients", same_as="client_id"),
    Table("patients"),
    Table("rom_profiles", references={"patient_id": "patients"}),
    Table("custom_exercises", references={"patient_id": "patients"}),
    Table("prescriptions", references={"patient_id": "patients",
                                       "rom_profile_id": "rom_profiles"}),
    Table("sessions", references={"prescription_id": "prescriptions",
                                  "patient_id": "patients"}),
    Table("rom_proposals", references={"patient_id": "patients", "session_id": "sessions",
                                       "rom_profile_id": "rom_profiles"}),
    Table("sample_blocks", references={"session_id": "sessions"}),
    Table("safety_events", references={"session_id": "sessions"}),
    Table("session_outcomes", key=None, references={"session_id": "sessions"}),
    Table("session_reports", key=None, references={"session_id": "sessions"}),
    Table("fhir_pushes", references={"session_id": "sessions"}),
    Table("audit_log", references={"patient_id": "patients"}),
)
NOT_COPIED = ("web_sessions", "fhir_access_tokens", "fhir_assertion_jtis", "fhir_exports")
_STATION_TABLES = ("sessions", "audit_log")


@dataclass
class CopyResult:
    copied: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)
    ids: dict[str, dict[int, int]] = field(default_factory=dict)

    def summary(self) -> dict:
        return {"copied": self.copied, "skipped": self.skipped,
                "ids": {t: {str(k): v for k, v in m.items()} for t, m in self.ids.items()
                        if t in ("patients", "prescriptions", "sessions", "custom_exercises")}}


def _rows(db, table: Table) -> list[dict]:
    order = table.key or next(iter(table.references))
    cursor = db.execute(f"SELECT * FROM {table.name} ORDER BY {order}")
    names = [c[0] for c in cursor.description]
    return [dict(zip(names, row)) for row in cursor.fetchall()]


def _same(value):
    return value.casefold() if isinstance(value, str) else value     # user names: NOCASE


def _existing(db, table: Table, values: list) -> dict:
    if not values:
        return {}
    marks = ", ".join("?" for _ in values)
    return {_same(row[0]): row[1] for row in db.execute(
        f"SELECT {table.same_as}, id FROM {table.name} WHERE {table.same_as} IN ({marks})",
        tuple(values)).fetchall()}


def _check_patients(source, target) -> None:
    mrns = [r[0] for r in source.execute("SELECT mrn FROM patients ORDER BY id").fetchall()]
    taken = sorted(_existing(target, Table("patients", same_as="mrn"), mrns)) if mrns else []
    if taken:
        raise InvalidInput("patients.mrn", taken[:10], "MRNs the target does not hold yet (these "
                           "patients are registered there already: merge them by hand, then "
                           "copy the rest)")


def _remap(table: Table, row: dict, ids: dict, station: str | None) -> dict:
    row = dict(row)
    for column, referenced in table.references.items():
        if row[column] is not None:
            row[column] = ids[referenced][row[column]]
    if table.name == "prescriptions":                   # a custom exercise is named by its id
        custom = custom_exercise_id(row["exercise"])
        if custom is not None:
            new = ids["custom_exercises"][custom]
            prefix = CUSTOM_PREFIX if str(row["exercise"]).startswith(CUSTOM_PREFIX) else ""
            row["exercise"] = f"{prefix}{new}"
    if table.name in _STATION_TABLES and row.get("station") is None:
        row["station"] = station
    if isinstance(row.get("pdf"), memoryview):
        row["pdf"] = bytes(row["pdf"])
    return row


def copy_database(source, target, *, station: str | None, source_name: str) -> CopyResult:
    """Copy every table of ``TABLES`` from ``source`` into ``target`` (both migrated to the
    same migrations); returns the counts and id maps."""
    result = CopyResult()
    with write_transaction(target):
        _check_patients(source, target)
        for table in TABLES:
            rows = _rows(source, table)
            ids = result.ids.setdefault(table.name, {})
            same = (_existing(target, table, [r[table.same_as] for r in rows])
                    if table.same_as else {})
            copied = skipped = 0
            for row in rows:
                if table.same_as and _same(row[table.same_as]) in same:
                    ids[row["id"]] = same[_same(row[table.same_as])]
                    skipped += 1
                    continue
                values = _remap(table, row, result.ids, station)
                if table.key is not None:
                    old = values.pop(table.key)
                    ids[old] = insert(target, table.name, values)
                else:
                    insert(target, table.name, values)
                copied += 1
            result.copied[table.name], result.skipped[table.name] = copied, skipped
        record_audit(target, principal=None, action="database.copy", method="CLI",
                     path="rehab db copy", station=station,
                     after={"from": source_name, **result.summary()})
    return result
