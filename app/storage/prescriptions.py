"""Prescriptions: an exercise planned for a patient, with everything it was planned from.

``rom`` is a snapshot of the ROM version used (``rom_profile_id``), ``segments_m`` the patient's
segment lengths then, ``parameters`` what was asked, and ``plan`` the exact trajectory: segment
durations and quintic coefficients (JSON floats round-trip exactly), keyframes and adjustments.
"""

from __future__ import annotations

from app.storage.database import NotFound, utc_now
from app.storage.records import encode_json, fetch_all, fetch_one, insert

_JSON = ("parameters", "rom", "segments_m", "plan", "interaction", "back_off")


def create_prescription(db, *, patient_id: int, robot: str, exercise: str, parameters: dict,
                        rom_profile_id: int, rom: dict, segments_m: dict, plan: dict,
                        notes: str | None, created_by: str,
                        interaction: dict | None = None, back_off: dict | None = None) -> dict:
    """``interaction``: the mode's settings (``ModeSettings.to_dict()``); None: passive.
    ``back_off``: the spasm back-off (``distance_deg``, ``speed_fraction``); None: off."""
    row = {"patient_id": patient_id, "robot": robot, "exercise": exercise,
           "parameters": encode_json(parameters), "rom_profile_id": rom_profile_id,
           "rom": encode_json(rom), "segments_m": encode_json(segments_m),
           "plan": encode_json(plan), "notes": notes, "created_by": created_by,
           "created_at": utc_now()}
    if interaction is not None:       # NULL is passive (and a pre-0007 file has no column)
        row["interaction"] = encode_json(interaction)
    if back_off is not None:          # NULL is off (and a pre-0009 file has no column)
        row["back_off"] = encode_json(back_off)
    return get_prescription(db, insert(db, "prescriptions", row))


def get_prescription(db, prescription_id: int) -> dict | None:
    """The row with every column (``interaction`` from migration 0007 on, ``back_off`` from
    0009 on)."""
    return fetch_one(db, "SELECT * FROM prescriptions WHERE id = ?", (prescription_id,), _JSON)


def require_prescription(db, prescription_id: int) -> dict:
    prescription = get_prescription(db, prescription_id)
    if prescription is None:
        raise NotFound("prescription", prescription_id)
    return prescription


def list_prescriptions(db, *, patient_id: int) -> list[dict]:
    """The patient's prescriptions without their plans (newest first)."""
    return fetch_all(db, "SELECT id, patient_id, robot, exercise, parameters, rom_profile_id, "
                         "notes, created_by, created_at, interaction, back_off FROM "
                         "prescriptions WHERE patient_id = ? ORDER BY id DESC", (patient_id,),
                     ("parameters", "interaction", "back_off"))
