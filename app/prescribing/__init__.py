"""Prescribing: plan an exercise for a stored patient, store it exactly, and re-make it.

:func:`rom_profile` turns a stored ROM version into a :class:`RomProfile`; :func:`plan_record`
plans within it and returns what a prescription stores (the exact trajectory: durations and
quintic coefficients, keyframes, adjustments); :func:`plan_from_record` re-makes that plan,
bit for bit, and validates it again at the control rate, against the snapshot or a newer ROM.
"""

from app.prescribing.plans import (MAX_TRAJECTORY_SAMPLES, plan_from_record, plan_record,
                                   rom_document, rom_profile, trajectory_json)
from app.trajectory.planner import MAX_PLANNED_S

__all__ = ["MAX_PLANNED_S", "MAX_TRAJECTORY_SAMPLES", "plan_from_record", "plan_record",
           "rom_document", "rom_profile", "trajectory_json"]
