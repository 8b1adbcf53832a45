"""ROM assessment: in transparent mode the patient (active ROM) or the clinician (passive ROM)
takes the arm to its extremes; the reached range per joint becomes a proposed ROM version,
which the clinician confirms (``PUT /patients/{pid}/rom`` with the proposal's ``rom``).

The reached range is the measured anatomical angles of the motion phase, per joint; a joint
that moved less than ``MIN_MOVED_DEG`` keeps its current range (it was not assessed). A range
is never proposed beyond the device limits, nor beyond the walls of the range the assessment ran
in (the arm was not allowed there): a reached bound within ``AT_WALL_DEG`` of a wall is flagged
``at_wall`` (the true range may lie beyond; widen the range and assess again).
"""

from __future__ import annotations

import numpy as np

from app.exceptions import InvalidInput
from app.motion.samples import PHASES

KINDS = ("active", "passive")
MIN_MOVED_DEG = 2.0
AT_WALL_DEG = 1.0
_MOTION = PHASES.index("motion")


def rom_proposal(recording, robot, rom, *, kind: str) -> dict:
    """The proposed ROM version from a transparent-mode ``recording`` on ``robot`` within the
    RomProfile ``rom`` it ran in: ``{"kind", "rom": <the PUT /rom document>, "joints": {id:
    {"reached_min_deg", "reached_max_deg", "assessed", "at_wall"}}}``."""
    if kind not in KINDS:
        raise InvalidInput("kind", kind, "one of " + ", ".join(KINDS))
    moving = recording.phase == _MOTION if recording.n else np.zeros(0, bool)
    if not moving.any():
        raise InvalidInput("recording", "no motion", "a recording with motion samples")
    angles = np.degrees(robot.anatomical_from_q(recording.q[moving]))
    reached_lo, reached_hi = angles.min(axis=0), angles.max(axis=0)
    device = np.degrees(robot.anatomical_from_q(robot.q_limits))
    device_lo, device_hi = device.min(axis=0), device.max(axis=0)
    document = rom.to_document()
    joints = {}
    for j, name in enumerate(robot.joint_names):
        assessed = bool(reached_hi[j] - reached_lo[j] >= MIN_MOVED_DEG)
        lo = float(np.clip(reached_lo[j], device_lo[j], device_hi[j]))
        hi = float(np.clip(reached_hi[j], device_lo[j], device_hi[j]))
        at_wall = bool(lo - rom.lo_deg[j] <= AT_WALL_DEG or rom.hi_deg[j] - hi <= AT_WALL_DEG)
        joints[name] = {"reached_min_deg": float(reached_lo[j]),
                        "reached_max_deg": float(reached_hi[j]), "assessed": assessed,
                        "at_wall": assessed and at_wall}
        if assessed:
            document["joints"][name] = {"min_deg": lo, "max_deg": hi}
    return {"kind": kind, "rom": document, "joints": joints}
