"""The driver's look at drives outside the bus cycle: referencing incremental encoders, the
statuswords when the cycle does not run, and whether a fault reset has worked."""

from __future__ import annotations

import time

import can
import numpy as np
from canopen.sdo import SdoAbortedError, SdoCommunicationError

from app.motion.drivers import DriverFault
from app.drives import cia402
from app.exceptions import InvalidInput

_SDO_ERRORS = (SdoCommunicationError, SdoAbortedError, can.CanError, OSError)


def referenced_offsets(nodes, site, q_ref, names) -> dict[str, int]:
    """The zero offset [counts] of every incremental joint of ``site`` standing at ``q_ref``
    [rad] (dof,) now, from its position read over SDO, by joint id."""
    q_ref = np.asarray(q_ref, dtype=float)
    if q_ref.shape != (len(site.joints),) or not np.all(np.isfinite(q_ref)):
        raise InvalidInput("q_ref", q_ref.tolist(), f"{len(site.joints)} finite angles [rad]")
    offsets = {}
    for j, drive in enumerate(site.joints):
        if drive.encoder != "incremental":
            continue
        try:
            counts = nodes[j].sdo[cia402.POSITION_ACTUAL].raw
        except _SDO_ERRORS as exc:
            raise DriverFault(f"{names[j]}: position not readable for the reference: {exc}"
                              ) from None
        units = drive.units
        offsets[drive.joint] = int(counts - round(units.direction * q_ref[j]
                                                  * units.counts_per_rad))
    return offsets


def statuswords_now(cycle, nodes) -> list[int]:
    """Every drive's statusword: from the next TPDO1 while the cycle runs (the last one may
    predate a fault that is latched already), else over SDO (a drive that does not answer
    counts as in fault: it gets the reset)."""
    if cycle.running:
        cycle.wait_fresh(cycle.seq, 3 * cycle.period_s, until_fault=False)
        return list(cycle.status)
    words = []
    for node in nodes:
        try:
            words.append(node.sdo[cia402.STATUSWORD].raw)
        except _SDO_ERRORS:
            words.append(0x08)
    return words


def recovery_problem(cycle, nodes, site) -> str | None:
    """Wait a few periods for the drives to recover; the remaining problem, if any."""
    period = site.period_s
    deadline = time.perf_counter() + 10 * period
    problem = "no sample"
    while time.perf_counter() < deadline:
        seq = cycle.seq
        if not cycle.wait_fresh(seq, 2 * period, until_fault=False):
            problem = "a drive does not answer SYNC (" + ", ".join(
                cycle.names[j] for j in sorted(cycle.silent)) + ")"
            continue
        faulted = [cycle.names[j] for j, w in enumerate(cycle.status) if w & 0x08]
        stale = [cycle.names[j] for j, node in enumerate(nodes)
                 if node.nmt.timestamp is None or time.time() - node.nmt.timestamp
                 > site.drive_heartbeat_timeout_ms * 1e-3]
        if not faulted and not stale:
            return None
        problem = "; ".join(part for part in (
            faulted and f"still in fault: {', '.join(faulted)}",
            stale and f"heartbeat lost: {', '.join(stale)}") if part)
    return problem
