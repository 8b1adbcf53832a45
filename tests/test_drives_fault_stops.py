"""Faults at the bus stop the arm: a killed drive, an EMCY, a drive falling out of operation
enabled, a drive whose heartbeat stops. Each, met by the real controller and supervisor over the
virtual bus, is a protective stop with power off and the reason (node, joint, code) recorded,
within two control periods (a silent drive: two more for the rig's tolerated misses; the
heartbeat: within its timeout)."""

import re
import time

import pytest

from app.drives import cia402
from tests.drives_rig import (
    ELBOW, ELBOW_P0_DEG, TOLERATED, controller_for, controller_priority, in_fresh_process, rig,
    stroke_motion, wait_until)

FAULT_AT_TICK = 150
PERIODS = 2


def _kill(drives):
    drives[ELBOW].kill()


def _emcy(drives):
    drives[ELBOW].inject_fault(0x2310)


def _lose_enable(drives):
    drives[ELBOW].lose_enable()


def _stop_heartbeat(drives):
    drives[ELBOW].stop_heartbeat()


@pytest.mark.parametrize("inject,reason,within_s", [
    (_kill, rf"node 4 \(elbow_flexion\): no TPDO answered SYNC {TOLERATED + 1} times within 4 "
     r"ms \(drive silent\)", (PERIODS + TOLERATED) * 0.004),
    (_emcy, r"node 4 \(elbow_flexion\): EMCY 0x2310 \(continuous over-current\), error "
     r"register 0x03", PERIODS * 0.004),
    (_lose_enable, r"node 4 \(elbow_flexion\): left operation enabled, statusword 0x0240 "
     r"\(switch on disabled\)", PERIODS * 0.004),
    (_stop_heartbeat, r"node 4 \(elbow_flexion\): heartbeat lost \(none within 50 ms\)",
     0.050 + PERIODS * 0.004),
], ids=["killed drive", "EMCY", "out of operation enabled", "heartbeat stops"])
@in_fresh_process
def test_a_bus_fault_is_a_protective_stop_with_the_reason(inject, reason, within_s):
    with rig("exo6", q0_deg=ELBOW_P0_DEG) as (robot, driver, drives, _):
        driver.enable()
        ctl, heartbeat = controller_for(robot, driver)
        wall = {}

        def on_tick(tick, t_s):
            heartbeat.beat()
            wall["last"] = time.perf_counter()
            if tick == FAULT_AT_TICK:                   # the elbow at ~7°/s
                inject(drives)
                wall["fault"] = time.perf_counter()
                wall["unjudged"] = driver.statistics["unjudged_cycles"]

        motion = stroke_motion(driver.period_s, 0.0, 1.0, duration_s=4.0)   # the lift in 4 s
        with controller_priority():
            result = ctl.run(motion, on_tick=on_tick)
        assert result.status == "aborted" and result.event.kind == "driver_fault"
        assert result.event.power_off
        assert re.fullmatch("driver fault: " + reason, result.stop_reason), (
            result.stop_reason, driver.statistics)
        # Periods in which this process itself was stalled are not judged (the drive did not
        # get its period): they add to the bound, and are counted; so does how late the
        # console's reader thread read the judging echoes (an ordinary thread, measured).
        stalled = driver.statistics["unjudged_cycles"] - wall["unjudged"]
        read_late = driver.statistics["echo_read_late_max_s"]
        latency = wall["last"] - wall["fault"]
        assert latency <= within_s + 0.001 + stalled * 0.004 + read_late, \
            f"stopped {latency * 1e3:.1f} ms after the fault ({stalled} stalled periods, " \
            f"echoes read up to {read_late * 1e3:.1f} ms late)"
        others = [d for j, d in enumerate(drives) if j != ELBOW and d.brake]
        wait_until(lambda: all(d.state is cia402.State.SWITCH_ON_DISABLED for d in others))
        unbraked = [d for d in drives if not d.brake]        # held powered: it would fall
        assert unbraked and all(d.state is cia402.State.OPERATION_ENABLED for d in unbraked)
        time.sleep(0.1)
        assert driver.read().fault == result.stop_reason.removeprefix("driver fault: ")


@in_fresh_process
def test_the_drives_stop_by_themselves_when_the_console_falls_silent():
    with rig("exo6") as (robot, driver, drives, _):
        driver.enable()
        silent_at = time.perf_counter()
        driver._cycle.stop()            # SYNC and the console's heartbeat stop, as in a crash
        took = wait_until(lambda: all(d.state is cia402.State.FAULT for d in drives),
                          timeout_s=0.5)
        assert took <= 0.100 + 0.010, f"{took * 1e3:.0f} ms"       # 0x1016: 100 ms
        assert all(d.emcy_sent == [0x8130] for d in drives)
        wait_until(lambda: "EMCY 0x8130 (heartbeat or life guard error)" in (
            driver.read().fault or ""))
        assert time.perf_counter() - silent_at < 0.5
