"""Patients and their ROM profiles. A ROM profile is never overwritten: each save is a version."""

from __future__ import annotations

import sqlite3

from app.exceptions import InvalidInput, StaleRecord
from app.storage.database import NotFound, utc_now
from app.storage.records import encode_json, fetch_all, fetch_one, insert, is_unique_violation

PATIENT_FIELDS = ("mrn", "name", "side", "sex", "birth_date", "height_m", "mass_kg", "upper_arm_m",
                  "forearm_m", "hand_m")
SEGMENT_FIELDS = {"upper_arm_m": "upper_arm", "forearm_m": "forearm", "hand_m": "hand"}
_COLUMNS = "id, " + ", ".join(PATIENT_FIELDS) + ", created_at, updated_at, revision"
_ROM_COLUMNS = ("id, patient_id, robot, kind, version, joints, max_velocity_deg_s, "
                "max_acceleration_deg_s2, humerus_twist, created_by, created_at")
# Who moved the arm when the range was measured: the clinician (passive: the range that bounds
# every motion) or the patient (active).
ROM_KINDS = ("passive", "active")


def _write_patient(db, action, fields: dict):
    try:
        return action()
    except sqlite3.IntegrityError as exc:
        if is_unique_violation(exc, "mrn"):
            raise InvalidInput("mrn", fields.get("mrn"), "an MRN no other patient has") from None
        raise


def create_patient(db, fields: dict) -> dict:
    unknown = set(fields) - set(PATIENT_FIELDS)
    if unknown:
        raise InvalidInput("patient", sorted(unknown)[0], ", ".join(PATIENT_FIELDS))
    now = utc_now()
    row = {**{name: fields.get(name) for name in PATIENT_FIELDS}, "created_at": now,
           "updated_at": now}
    pid = _write_patient(db, lambda: insert(db, "patients", row), fields)
    return get_patient(db, pid)


def get_patient(db, pid: int) -> dict | None:
    return fetch_one(db, f"SELECT {_COLUMNS} FROM patients WHERE id = ?", (pid,))


def require_patient(db, pid: int) -> dict:
    patient = get_patient(db, pid)
    if patient is None:
        raise NotFound("patient", pid)
    return patient


def update_patient(db, pid: int, fields: dict, *, if_revision: int | None = None) -> dict:
    """Change the record (its ``revision`` + 1); with ``if_revision``, only if that is still the
    stored revision (else :class:`StaleRecord`): a compare-and-set in the UPDATE itself."""
    unknown = set(fields) - set(PATIENT_FIELDS)
    if unknown:
        raise InvalidInput("patient", sorted(unknown)[0], ", ".join(PATIENT_FIELDS))
    current = require_patient(db, pid)
    if if_revision is not None and current["revision"] != if_revision:
        raise StaleRecord("patient", pid, etag(if_revision), etag(current["revision"]))
    if fields:
        changes = {**fields, "updated_at": utc_now()}
        assignments = ", ".join(f"{name} = ?" for name in changes)
        guard, params = ("AND revision = ?", (if_revision,)) if if_revision is not None else ("", ())
        cursor = _write_patient(db, lambda: db.execute(
            f"UPDATE patients SET {assignments}, revision = revision + 1 WHERE id = ? {guard}",
            (*changes.values(), pid, *params)), fields)
        if cursor.rowcount == 0:
            latest = require_patient(db, pid)
            raise StaleRecord("patient", pid, etag(if_revision), etag(latest["revision"]))
    return get_patient(db, pid)


def etag(revision: int) -> str:
    """The HTTP entity tag of a patient record's revision."""
    return f'W/"{int(revision)}"'


def revision_of(if_match: str) -> int:
    """The revision an If-Match header names (``W/"3"``, ``"3"``)."""
    text = if_match.strip()
    text = text[2:] if text.startswith("W/") else text
    if not (len(text) >= 3 and text[0] == text[-1] == '"' and text[1:-1].isdigit()):
        raise InvalidInput("If-Match", if_match, 'the ETag of the record, e.g. W/"3" '
                           "(from GET /patients/{pid})")
    return int(text[1:-1])


def list_patients(db, *, search: str | None = None, limit: int = 100,
                  offset: int = 0) -> tuple[list[dict], int]:
    """Patients by id, filtered by a case-insensitive substring of name or MRN; and the total."""
    where, params = "", ()
    if search:
        pattern = "%" + search.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_") + "%"
        where = "WHERE name LIKE ? ESCAPE '\\' OR mrn LIKE ? ESCAPE '\\'"
        params = (pattern, pattern)
    total = db.execute(f"SELECT count(*) FROM patients {where}", params).fetchone()[0]
    rows = fetch_all(db, f"SELECT {_COLUMNS} FROM patients {where} ORDER BY id LIMIT ? OFFSET ?",
                     (*params, limit, offset))
    return rows, total


def patient_ids(db) -> list[int]:
    """Every patient's id, in id order."""
    return [row[0] for row in db.execute("SELECT id FROM patients ORDER BY id").fetchall()]


def segments_m(patient: dict) -> dict[str, float]:
    """The patient's segment lengths that are set, as ``robot.with_segments`` takes them."""
    return {name: patient[field] for field, name in SEGMENT_FIELDS.items()
            if patient.get(field) is not None}


# -- ROM profiles ----------------------------------------------------------------------------------
def add_rom_version(db, pid: int, *, robot: str, joints: dict, max_velocity_deg_s: float,
                    max_acceleration_deg_s2: float, created_by: str,
                    humerus_twist: dict | None = None, kind: str = "passive") -> dict:
    """Insert the next version of the patient's ROM on ``robot`` (call inside ``db.atomic()``);
    ``kind`` passive (the default, the range that bounds motion) or active. Both kinds share
    one version count per robot."""
    _check_kind(kind)
    require_patient(db, pid)
    version = db.execute("SELECT coalesce(max(version), 0) + 1 FROM rom_profiles "
                         "WHERE patient_id = ? AND robot = ?", (pid, robot)).fetchone()[0]
    rid = insert(db, "rom_profiles", {
        "patient_id": pid, "robot": robot, "kind": kind, "version": version,
        "joints": encode_json(joints), "max_velocity_deg_s": float(max_velocity_deg_s),
        "max_acceleration_deg_s2": float(max_acceleration_deg_s2),
        "humerus_twist": None if humerus_twist is None else encode_json(humerus_twist),
        "created_by": created_by, "created_at": utc_now()})
    return fetch_one(db, f"SELECT {_ROM_COLUMNS} FROM rom_profiles WHERE id = ?", (rid,),
                     ("joints", "humerus_twist"))


def current_rom(db, pid: int, robot: str | None = None, kind: str = "passive") -> dict | None:
    """The latest version of ``kind`` on ``robot`` (None: the latest saved on any robot); the
    default, passive, is the range that bounds motion."""
    _check_kind(kind)
    where, params = ("AND robot = ?", (pid, kind, robot)) if robot else ("", (pid, kind))
    return fetch_one(db, f"SELECT {_ROM_COLUMNS} FROM rom_profiles WHERE patient_id = ? "
                         f"AND kind = ? {where} ORDER BY id DESC LIMIT 1", params,
                     ("joints", "humerus_twist"))


def rom_history(db, pid: int, robot: str | None = None, kind: str | None = None) -> list[dict]:
    """Every version (of ``kind``, None: both), newest first."""
    where, params = "", [pid]
    if robot:
        where, params = where + " AND robot = ?", [*params, robot]
    if kind is not None:
        _check_kind(kind)
        where, params = where + " AND kind = ?", [*params, kind]
    return fetch_all(db, f"SELECT {_ROM_COLUMNS} FROM rom_profiles WHERE patient_id = ?{where} "
                         "ORDER BY id DESC", params, ("joints", "humerus_twist"))


def _check_kind(kind: str) -> None:
    if kind not in ROM_KINDS:
        raise InvalidInput("kind", kind, "one of " + ", ".join(ROM_KINDS))
