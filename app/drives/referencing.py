"""Position references of incremental axes: made (a clinician-confirmed pose), kept (per station,
by the console's store) and reused at a later start-up only where that is safe.

An incremental encoder counts from an arbitrary value at power-up, so a stored zero offset is
valid only while the drive has kept its power since the reference. The driver cannot see a
power cycle that happened while it was away; the drive tells it: at the reference a random
**power marker** is written into the drive's RAM (0x607C, home offset: never saved here, as the
console never sends 0x1010 store-parameters, so a power-up returns it to its default), and a
start-up that reads the same marker back knows the count has run on since. Any other value, an
unreadable one, or no stored reference: the axis is unreferenced (fail closed) and ``enable``
refuses it until it is referenced again.
"""

from __future__ import annotations

import secrets
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import can
from canopen.sdo import SdoAbortedError, SdoCommunicationError

from app.motion.drivers import DriverFault

POWER_MARKER = 0x607C                  # home offset, INTEGER32 in RAM
_SDO_ERRORS = (SdoCommunicationError, SdoAbortedError, can.CanError, OSError)


@dataclass(frozen=True)
class AxisReference:
    """One axis's reference state: ``referenced``; how (``method`` confirmed_pose | homing,
    ``homing_method``), the pose ``q_ref_rad`` and ``zero_offset_counts``, the drive's
    ``power_marker``, ``by_whom``, ``at`` (ISO 8601, UTC); ``reason`` when not referenced;
    ``restored``: taken from the store at this start-up (False: made or lost now)."""

    joint: str
    node_id: int
    referenced: bool
    method: str | None = None
    homing_method: int | None = None
    q_ref_rad: float | None = None
    zero_offset_counts: int | None = None
    power_marker: int | None = None
    by_whom: str | None = None
    at: str | None = None
    reason: str | None = None
    restored: bool = False

    def document(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def confirmed_references(nodes, site, q_ref, offsets: Mapping[str, int], *,
                         by_whom: str | None) -> dict[str, AxisReference]:
    """The incremental axes referenced at ``q_ref`` [rad] (dof,) with ``offsets`` [counts]:
    a fresh power marker written into each drive and read back."""
    at = _now()
    made = {}
    for j, drive in enumerate(site.joints):
        if drive.joint not in offsets:
            continue
        marker = secrets.randbits(31) + 1                       # never the default 0
        try:
            # Configuration is written in pre-operational, as the start-up does first.
            nodes[j].nmt.state = "PRE-OPERATIONAL"
            nodes[j].sdo[POWER_MARKER].raw = marker
            kept = nodes[j].sdo[POWER_MARKER].raw
        except _SDO_ERRORS as exc:
            raise DriverFault(f"{drive.joint}: the power marker (0x607C) could not be written "
                              f"for the reference: {exc}") from None
        if kept != marker:
            raise DriverFault(f"{drive.joint}: the power marker (0x607C) reads {kept}, not the "
                              f"{marker} written: the reference cannot be kept")
        made[drive.joint] = AxisReference(
            drive.joint, drive.node_id, True, "confirmed_pose", None, float(q_ref[j]),
            int(offsets[drive.joint]), marker, by_whom, at)
    return made


def restored_references(nodes, site, stored: Iterable[Mapping]) -> dict[str, AxisReference]:
    """Every incremental axis of ``site`` from its newest stored row (``stored``: rows of
    :mod:`app.storage.drive_references` for this station and robot): referenced again when
    the drive still holds the row's power marker, else unreferenced with the reason."""
    newest = {row["joint"]: row for row in stored}
    out = {}
    for j, drive in enumerate(site.joints):
        if drive.encoder != "incremental":
            continue
        row = newest.get(drive.joint)
        lost = AxisReference(drive.joint, drive.node_id, False)
        if row is None or not row["referenced"] or row["node_id"] != drive.node_id:
            out[drive.joint] = lost if row is None else _lost(
                lost, "the stored state is unreferenced" if not row["referenced"] else
                f"the stored reference is of node {row['node_id']}, not {drive.node_id}")
            continue
        try:
            marker = nodes[j].sdo[POWER_MARKER].raw
        except _SDO_ERRORS as exc:
            out[drive.joint] = _lost(lost, f"power marker (0x607C) not readable: {exc}")
            continue
        if marker != row["power_marker"]:
            out[drive.joint] = _lost(lost, f"the drive lost power since the reference of "
                                           f"{row['at']} (power marker {marker}, stored "
                                           f"{row['power_marker']}): reference it again")
            continue
        out[drive.joint] = AxisReference(
            drive.joint, drive.node_id, True, row["method"], row["homing_method"],
            row["q_ref_rad"], int(row["zero_offset_counts"]), marker, row["by_whom"],
            row["at"], restored=True)
    return out


def _lost(lost: AxisReference, reason: str) -> AxisReference:
    return AxisReference(lost.joint, lost.node_id, False, reason=reason, at=_now())


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S+00:00", time.gmtime())


def unreferenced_message(axes: list[tuple[str, str]],
                         references: Mapping[str, AxisReference]) -> str:
    """``enable``'s refusal naming every unreferenced axis ((name, joint id) pairs), and why
    where known."""
    parts = []
    for name, joint in axes:
        known = references.get(joint)
        parts.append(name if known is None or known.reason is None
                     else f"{name} ({known.reason})")
    return (f"{', '.join(parts)}: incremental encoder not referenced (unhomed); confirm the "
            "reference pose (driver.reference) before enabling")
