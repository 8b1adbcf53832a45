"""Drive faults for the dry run (``rehab simulate --driver canopen --fault KIND --fault-at-s T``):
real faults of the simulated bus and drives, not a wrapper that fakes the driver's state.

- ``can_send_error``: one CAN frame is refused by the bus at T (the stop names "transmit");
- ``drive_enabled_at_start``: every drive is found in operation enabled, its target away from
  where it stands, when the console starts (the start-up is refused, nothing moves);
- ``following_error``: the elbow's drive loses its torque at T (2 per mille of rated: a current
  limit, a failing phase) and lags its targets (EMCY 0x8611 once the error is beyond the window
  for longer than its time);
- ``unhomed``: the incremental joints are left unreferenced (``enable`` refuses them).
"""

from __future__ import annotations

import threading
import time

CANOPEN_FAULT_KINDS = ("can_send_error", "drive_enabled_at_start", "following_error", "unhomed")
STALE_TARGET_COUNTS = 20_000     # the target a drive left enabled still holds (1-4° at a joint)
ELBOW = 3


def driver_options(kind: str | None) -> dict:
    """What the simulated drives need before they start, for fault ``kind``."""
    if kind == "drive_enabled_at_start":
        return {"enabled_at_start_offset_counts": STALE_TARGET_COUNTS}
    if kind == "unhomed":
        return {"reference": False}
    return {}


def arm(driver, kind: str, at_s: float) -> threading.Timer | None:
    """Inject fault ``kind`` at driver time ``at_s`` into the enabled ``driver`` (a
    CanopenDriver on simulated drives); the timer that does it, if one is needed."""
    if kind == "can_send_error":
        driver.network.bus.fail_sends(1, at=driver.time_origin + at_s)
        return None
    if kind == "following_error":
        drives = driver.owned[0]
        timer = threading.Timer(max(0.0, driver.time_origin + at_s - time.perf_counter()),
                                drives[ELBOW].weaken)
        timer.daemon = True
        timer.start()
        return timer
    return None
