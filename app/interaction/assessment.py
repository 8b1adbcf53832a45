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

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from app.exceptions import InvalidInput
from app.interaction.motion_samples import motion_samples

if TYPE_CHECKING:                    # types only
    from app.control.recording import Recording
    from app.kinematics import Robot
    from app.motion.samples import SampleBlock
    from app.trajectory import RomProfile

KINDS = ("active", "passive")
MIN_MOVED_DEG = 2.0
AT_WALL_DEG = 1.0


def reached_range(source: Recording | SampleBlock,
                  robot: Robot) -> dict[str, tuple[float, float]]:
    """Per joint, the measured anatomical range [deg] of the motion phase of ``source`` (a
    recording or a session's stored samples, :func:`motion_samples`)."""
    q = motion_samples(source).q
    if not len(q):
        raise InvalidInput("recording", "no motion", "a recording with motion samples")
    angles = np.degrees(robot.anatomical_from_q(q))
    return {name: (float(lo), float(hi)) for name, lo, hi in
            zip(robot.joint_names, angles.min(axis=0), angles.max(axis=0))}


def rom_proposal(recording: Recording | SampleBlock, robot: Robot, rom: RomProfile, *,
                 kind: str) -> dict[str, Any]:
    """The proposed ROM version from a transparent-mode ``recording`` on ``robot`` within the
    RomProfile ``rom`` it ran in: ``{"kind", "rom": <the PUT /rom document>, "joints": {id:
    {"reached_min_deg", "reached_max_deg", "assessed", "at_wall"}}}``."""
    if kind not in KINDS:
        raise InvalidInput("kind", kind, "one of " + ", ".join(KINDS))
    return proposal_from_reached(reached_range(recording, robot), robot, rom, kind=kind)


def proposal_from_reached(reached: Mapping[str, tuple[float, float]], robot: Robot,
                          rom: RomProfile, *, kind: str) -> dict[str, Any]:
    """:func:`rom_proposal` from the ranges reached per joint ``{joint: (min_deg, max_deg)}``
    (anatomical); a joint left out was not assessed and keeps its range."""
    if kind not in KINDS:
        raise InvalidInput("kind", kind, "one of " + ", ".join(KINDS))
    for name, (lo, hi) in reached.items():
        if name not in robot.joint_names:
            raise InvalidInput("reached", name, "joints of " + robot.id + ": "
                               + ", ".join(robot.joint_names))
        if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
            raise InvalidInput(f"reached.{name}", [lo, hi], "finite min_deg <= max_deg")
    device = np.degrees(robot.anatomical_from_q(robot.q_limits))
    device_lo, device_hi = device.min(axis=0), device.max(axis=0)
    document = rom.to_document()
    joints: dict[str, dict[str, float | bool | None]] = {}
    for j, name in enumerate(robot.joint_names):
        if name not in reached:
            joints[name] = {"reached_min_deg": None, "reached_max_deg": None,
                            "assessed": False, "at_wall": False}
            continue
        reached_lo, reached_hi = reached[name]
        assessed = bool(reached_hi - reached_lo >= MIN_MOVED_DEG)
        lo = float(np.clip(reached_lo, device_lo[j], device_hi[j]))
        hi = float(np.clip(reached_hi, device_lo[j], device_hi[j]))
        at_wall = bool(lo - rom.lo_deg[j] <= AT_WALL_DEG or rom.hi_deg[j] - hi <= AT_WALL_DEG)
        joints[name] = {"reached_min_deg": float(reached_lo),
                        "reached_max_deg": float(reached_hi), "assessed": assessed,
                        "at_wall": assessed and at_wall}
        if assessed:
            document["joints"][name] = {"min_deg": lo, "max_deg": hi}
    return {"kind": kind, "rom": document, "joints": joints}
