"""CANopen timings: the SYNC the driver produces for exo7's 7 simulated drives on the virtual bus,
measured from the SYNC frames' bus timestamps on a listener of its own, under the console's load
(the real controller and supervisor streaming CSP targets, the live view's snapshots serialised
as the dashboard's WebSocket does; under SCHED_FIFO where permitted), for 10 minutes (``--quick``:
2 s); the longest gap between the console's heartbeats on the bus, which the drives' consumer
timeout (0x1016) must exceed; and how long a killed drive takes to show in ``JointState.fault``.
"""

from __future__ import annotations

import json
import math
import re
import time
import uuid

import can
import numpy as np

from app.bench import Timing
from app.control.controller import Controller, Heartbeat, Motion, MotionRefused
from app.drives import simulated_canopen_driver
from app.drives.startup import SYNC_COB_ID
from app.kinematics import load_robot
from app.safety import SafetyLimits, Supervisor
from app.twin.pacing import realtime_priority

DURATION_S, QUICK_S = 600.0, 2.0


class _BusTimes(can.Listener):
    def __init__(self, heartbeat_id: int):
        self.syncs: list[float] = []
        self.heartbeats: list[float] = []
        self._heartbeat_id = heartbeat_id

    def on_message_received(self, msg) -> None:
        if msg.arbitration_id == SYNC_COB_ID:
            self.syncs.append(msg.timestamp)
        elif msg.arbitration_id == self._heartbeat_id:
            self.heartbeats.append(msg.timestamp)


def run(*, quick: bool) -> list[Timing]:
    robot = load_robot("exo7")
    duration_s = QUICK_S if quick else DURATION_S
    channel = f"bench-drives-{uuid.uuid4().hex}"
    driver, drives = simulated_canopen_driver(robot, channel=channel)
    times = _BusTimes(0x700 + driver.site.master_node_id)
    listener = can.Bus(interface="virtual", channel=channel)
    notifier = can.Notifier(listener, [times], timeout=0.05)
    try:
        driver.enable()
        period = driver.period_s
        first_sync, first_beat = len(times.syncs), len(times.heartbeats)
        with realtime_priority():
            faults = _console_load(driver, robot, duration_s)
        syncs = np.array(times.syncs[first_sync:])
        beats = np.array(times.heartbeats[first_beat:])
        detection_s = _kill_to_fault(driver, drives[3])
        timeout_ms = driver.site.master_heartbeat_timeout_ms
    finally:
        driver.close()
        drives.close()
        notifier.stop()
        listener.shutdown()
    intervals = np.diff(syncs)
    jitter = np.abs(intervals - period)
    n = len(intervals)
    p50, p99 = np.percentile(jitter, [50, 99])
    gap = float(np.diff(beats).max()) if len(beats) > 1 else math.nan
    name = f"{len(drives)} drives, 250 Hz, {duration_s:g} s"
    return [
        Timing("drives", f"SYNC period, {name}", n, "period", float(intervals.mean())),
        Timing("drives", f"SYNC jitter p50, {name}", n, "period", float(p50)),
        Timing("drives", f"SYNC jitter p99, {name}", n, "period", float(p99), 1e-3),
        Timing("drives", f"SYNC jitter max, {name}", n, "period", float(jitter.max())),
        # The drives fault when the console's heartbeat is older than 0x1016's timeout: the
        # longest gap measured must stay below it (with room).
        Timing("drives", "console heartbeat, longest gap", len(beats), "gap", gap,
               timeout_ms * 1e-3 / 2),
        Timing("drives", "killed drive to JointState.fault", 1, "fault", detection_s,
               2 * period),     # NaN: a fault (a stall of this process) came first
    ] + [Timing("drives", f"faults resumed in the run (n): {reason}", count, "fault", 0.0)
         for reason, count in sorted(faults.items(), key=lambda kv: -kv[1])]


def _console_load(driver, robot, duration_s: float) -> dict[str, int]:
    """The controller and supervisor run a ±5° sine on every joint for ``duration_s`` (in runs
    of at most a minute), the live view's snapshots serialised every 10 ticks. A fault (on a
    loaded machine: this process stalled beyond a timeout) is counted, resumed and the run goes
    on. Every run is centred on the pose the bench started in (the controller approaches it
    from where a stop left the arm): centred on the stopped pose instead, the sine walked a
    little further after each fault and left the device limits after enough of them. The
    faults by reason."""
    period, dof = driver.period_s, robot.dof
    limits = SafetyLimits(q_lo=robot.q_limits[0], q_hi=robot.q_limits[1],
                          qd_max=np.full(dof, math.radians(30)),
                          qdd_max=np.full(dof, math.radians(60)),
                          interaction_max=np.full(dof, 40.0))
    heartbeat = Heartbeat()

    def publish(snapshot: dict) -> None:
        json.dumps(snapshot, default=_plain)          # what the live view sends

    controller = Controller(driver, Supervisor(limits, robot.joint_names, period),
                            heartbeat=heartbeat, publish=publish)
    faults: dict[str, int] = {}
    centre = driver.read().q.copy()
    end = time.perf_counter() + duration_s
    while (left := end - time.perf_counter()) > period:
        try:
            result = controller.run(_sine(centre, min(left, 60.0), period),
                                    on_tick=lambda tick, t_s: heartbeat.beat())
            reason = None if result.status == "completed" else (result.stop_reason
                                                                or result.status)
        except MotionRefused as exc:       # a fault latched again between resume and run
            reason = f"refused: {exc}"
        if reason is not None:
            # One row per kind of fault: the numbers in a reason vary from one to the next.
            reason = re.sub(r"-?\d[\d.]*", "#", reason)[:70]
            faults[reason] = faults.get(reason, 0) + 1
            if not _resumed(controller, driver, heartbeat):
                faults["not resumable: the run ended early"] = 1
                break
    return faults


def _resumed(controller, driver, heartbeat, tries: int = 5) -> bool:
    for _ in range(tries):
        time.sleep(0.2)
        heartbeat.beat()
        try:
            controller.resume()
            driver.enable()
            return True
        except Exception:                       # noqa: BLE001 - a resume refused: try again
            continue
    return False


def _sine(q0, duration_s: float, period: float) -> Motion:
    """±5° at 0.25 Hz on every joint around ``q0``, faded in over 2 s (it starts at rest)."""
    t = np.arange(round(duration_s / period) + 1) * period
    ramp = np.minimum(t / 2.0, 1.0)[:, None]
    q = q0 + math.radians(5.0) * ramp * np.sin(2 * math.pi * 0.25 * t)[:, None]
    qd = np.gradient(q, period, axis=0)
    return Motion(q, qd, np.gradient(qd, period, axis=0))


def _plain(value):
    return value.tolist() if isinstance(value, np.ndarray) else str(value)


def _kill_to_fault(driver, drive) -> float:
    """Seconds from killing ``drive`` to the fault in ``driver.read()``; NaN when the driver
    had a fault already."""
    if driver.read().fault is not None:
        return math.nan
    killed_at = time.perf_counter()
    drive.kill()
    while driver.read().fault is None and time.perf_counter() - killed_at < 1.0:
        time.sleep(0.0001)
    return time.perf_counter() - killed_at
