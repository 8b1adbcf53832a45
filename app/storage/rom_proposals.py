"""ROM proposals: what a ROM assessment proposes, stored, not applied, until the clinician
confirms it; the confirmation saves the proposal's document as the patient's next ROM version of
the proposal's kind (:func:`app.storage.patients.add_rom_version`)."""

from __future__ import annotations

from app.exceptions import Conflict
from app.storage.database import NotFound, utc_now
from app.storage.patients import ROM_KINDS, add_rom_version, require_patient
from app.storage.records import encode_json, fetch_all, fetch_one, insert, update

_COLUMNS = ("id, patient_id, robot, kind, source, session_id, document, reached, created_by, "
            "created_at, rom_profile_id, confirmed_by, confirmed_at")
_JSON = ("document", "reached")


def create_proposal(db, pid: int, *, robot: str, kind: str, source: str, document: dict,
                    reached: dict, created_by: str, session_id: int | None = None) -> dict:
    """Store a proposal: ``document`` the ``PUT /rom`` document it would save, ``reached`` per
    joint what the assessment reached (call inside ``db.atomic()``)."""
    if kind not in ROM_KINDS:
        raise ValueError(f"kind {kind!r}")
    require_patient(db, pid)
    key = insert(db, "rom_proposals", {
        "patient_id": pid, "robot": robot, "kind": kind, "source": source,
        "session_id": session_id, "document": encode_json(document),
        "reached": encode_json(reached), "created_by": created_by, "created_at": utc_now()})
    return get_proposal(db, pid, key)


def get_proposal(db, pid: int, key: int) -> dict:
    row = fetch_one(db, f"SELECT {_COLUMNS} FROM rom_proposals WHERE id = ? AND patient_id = ?",
                    (key, pid), _JSON)
    if row is None:
        raise NotFound("ROM proposal", key)
    return row


def list_proposals(db, pid: int) -> list[dict]:
    """The patient's proposals, newest first."""
    require_patient(db, pid)
    return fetch_all(db, f"SELECT {_COLUMNS} FROM rom_proposals WHERE patient_id = ? "
                         "ORDER BY id DESC", (pid,), _JSON)


def confirm_proposal(db, pid: int, key: int, *, confirmed_by: str) -> tuple[dict, dict]:
    """Save the proposal as the next ROM version of its kind; (the proposal, the version).
    A proposal is confirmed once (Conflict). Call inside ``db.atomic()``."""
    proposal = get_proposal(db, pid, key)
    if proposal["rom_profile_id"] is not None:
        raise Conflict("proposal", key, "a proposal not confirmed yet",
                       f"ROM proposal {key} was confirmed already (ROM version id "
                       f"{proposal['rom_profile_id']})")
    document = proposal["document"]
    saved = add_rom_version(db, pid, robot=proposal["robot"], kind=proposal["kind"],
                            joints=document["joints"],
                            max_velocity_deg_s=document["max_velocity_deg_s"],
                            max_acceleration_deg_s2=document["max_acceleration_deg_s2"],
                            humerus_twist=document.get("humerus_twist"),
                            created_by=confirmed_by)
    update(db, "rom_proposals", key, {"rom_profile_id": saved["id"],
                                      "confirmed_by": confirmed_by, "confirmed_at": utc_now()})
    return get_proposal(db, pid, key), saved
