"""Drive references per station and axis (migration 0012): appended events, the newest row of
an axis is its state. Written by the session manager when the controller process reports what
its CANopen driver referenced or found lost; read back at the next driver start-up (which
reuses an offset only where the drive proves it kept its power) and by ``GET /controller``."""

from __future__ import annotations

from app.storage.database import utc_now
from app.storage.records import fetch_all, insert

METHODS = ("confirmed_pose", "homing")


def record_reference(db, *, station: str, robot: str, joint: str, node_id: int,
                     referenced: bool, method: str | None = None,
                     homing_method: int | None = None, q_ref_rad: float | None = None,
                     zero_offset_counts: int | None = None, power_marker: int | None = None,
                     reason: str | None = None, by_whom: str | None = None,
                     at: str | None = None) -> int:
    """Append one axis's event (inside the caller's transaction); its row id."""
    if referenced and method not in METHODS:
        raise ValueError(f"method: got {method!r}; allowed: {', '.join(METHODS)}")
    return insert(db, "drive_references", {
        "station": station, "robot": robot, "joint": joint, "node_id": int(node_id),
        "referenced": int(bool(referenced)), "method": method, "homing_method": homing_method,
        "q_ref_rad": q_ref_rad, "zero_offset_counts": zero_offset_counts,
        "power_marker": power_marker, "reason": reason, "by_whom": by_whom,
        "at": at or utc_now()})


def current_references(db, *, station: str, robot: str | None = None) -> list[dict]:
    """The newest row of every axis of ``station`` (of ``robot`` only, when given), by robot
    and node; ``referenced`` as a bool."""
    where, params = "station = ?", [station]
    if robot is not None:
        where, params = where + " AND robot = ?", [station, robot]
    rows = fetch_all(db, f"SELECT * FROM drive_references WHERE id IN (SELECT MAX(id) FROM "
                         f"drive_references WHERE {where} GROUP BY robot, joint) "
                         "ORDER BY robot, node_id", params)
    for row in rows:
        row["referenced"] = bool(row["referenced"])
    return rows
