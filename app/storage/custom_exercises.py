"""A patient's custom exercises: every save a new, immutable version (migration 0006)."""

from __future__ import annotations

from app.storage.database import NotFound, utc_now
from app.storage.records import encode_json, fetch_all, fetch_one, insert

_JSON = ("marker_map", "segments_m", "captured", "keyframes")
_SUMMARY = ("id, patient_id, name, version, robot, source_kind, source_name, source_sha256, "
            "created_by, created_at")
CUSTOM_PREFIX = "custom-"


def create_custom_exercise(db, *, patient_id: int, name: str, robot: str, source_kind: str,
                           keyframes: list[dict], created_by: str, source_name: str | None = None,
                           source_sha256: str | None = None, marker_map: dict | None = None,
                           segments_m: dict | None = None, captured: dict | None = None) -> dict:
    """Save a new version of the patient's exercise ``name`` (inside the caller's transaction)."""
    row = db.execute("SELECT COALESCE(MAX(version), 0) FROM custom_exercises WHERE "
                     "patient_id = ? AND name = ?", (patient_id, name)).fetchone()
    eid = insert(db, "custom_exercises", {
        "patient_id": patient_id, "name": name, "version": row[0] + 1, "robot": robot,
        "source_kind": source_kind, "source_name": source_name, "source_sha256": source_sha256,
        "marker_map": encode_json(marker_map), "segments_m": encode_json(segments_m),
        "captured": encode_json(captured), "keyframes": encode_json(keyframes),
        "created_by": created_by, "created_at": utc_now()})
    return get_custom_exercise(db, eid)


def get_custom_exercise(db, exercise_id: int) -> dict | None:
    return fetch_one(db, "SELECT * FROM custom_exercises WHERE id = ?", (exercise_id,), _JSON)


def require_custom_exercise(db, exercise_id: int) -> dict:
    record = get_custom_exercise(db, exercise_id)
    if record is None:
        raise NotFound("exercise", exercise_id)
    return record


def list_custom_exercises(db, *, patient_id: int) -> list[dict]:
    """The patient's custom exercises without their captured angles (newest first)."""
    return fetch_all(db, f"SELECT {_SUMMARY}, keyframes FROM custom_exercises WHERE "
                         "patient_id = ? ORDER BY id DESC", (patient_id,), ("keyframes",))


def custom_exercise_id(exercise: object) -> int | None:
    """The stored id a prescription's ``exercise`` names (``custom-7``, ``7`` or 7), or None for
    a template id."""
    if isinstance(exercise, bool):
        return None
    if isinstance(exercise, int):
        return exercise
    text = str(exercise)
    if text.startswith(CUSTOM_PREFIX):
        text = text[len(CUSTOM_PREFIX):]
    return int(text) if text.isdigit() else None
