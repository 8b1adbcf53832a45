"""How fast the drives' own faults reach ``JointState.fault``, in 20 of 20 runs: a following
error beyond the window (0x6065) for longer than its time (0x6066), and an unplugged drive.
And a joint without a brake: with its power removed it falls in the simulator, and the stop
holds it powered instead."""

import math
import time

import numpy as np

from app.drives import cia402
from tests.drives_rig import (ELBOW, ELBOW_P0_DEG, controller_for, controller_priority,
                              in_fresh_process, rig, stroke_motion, wait_until)

RUNS = 20
WRIST = 5


def _latched_at(driver) -> float:
    """When the driver latched its last fault (perf_counter s): the time the fault was in
    ``JointState.fault``, without the test's polling."""
    return driver.faults[-1][0] + driver.time_origin


@in_fresh_process
def test_a_following_error_beyond_the_window_shows_in_joint_fault_within_its_time_20_of_20():
    with rig("exo6", q0_deg=ELBOW_P0_DEG) as (robot, driver, drives, _):
        site, period = driver.site, driver.period_s
        # The target goes out at the next SYNC (up to a period away) and is latched there; the
        # drive judges the error once a period and faults in the first period beyond 0x6066
        # (the 6th: 24 ms), sending EMCY at once; one period of margin: 32 ms.
        beyond = math.floor(site.following_error_timeout_ms * 1e-3 / period + 1e-9) + 1
        bound_s = (beyond + 2) * period
        took = []
        for run in range(RUNS):
            state = driver.enable()
            drives[ELBOW].jam()                                  # the elbow is blocked
            q = state.q.copy()
            q[ELBOW] += site.following_error_window * 1.5        # 3°: beyond the 2° window
            driver.command(q, np.zeros(robot.dof))
            start = time.perf_counter()
            while driver.read().fault is None and time.perf_counter() - start < 1.0:
                driver.command(q, np.zeros(robot.dof))
                driver.sync()
            took.append(_latched_at(driver) - start)
            assert "node 4 (elbow_flexion): EMCY 0x8611 (following error)" in \
                driver.read().fault, driver.read().fault
            drives[ELBOW].jam(False)
            wait_until(lambda: drives[ELBOW].state is cia402.State.FAULT)
            driver.reset_fault()
            assert driver.read().fault is None, run
        assert max(took) <= bound_s, [f"{t * 1e3:.0f}" for t in took]


@in_fresh_process
def test_an_unplugged_drive_shows_in_joint_fault_within_two_periods_20_of_20():
    took, stalled = [], []
    for _ in range(RUNS):
        with rig("exo6", q0_deg=ELBOW_P0_DEG, missed_syncs_tolerated=0) as (
                robot, driver, drives, _):
            driver.enable()
            time.sleep(0.02)
            assert driver.read().fault is None, driver.read().fault
            unjudged = driver.statistics["unjudged_cycles"]
            start = time.perf_counter()
            drives[ELBOW].kill()                                 # the cable is pulled
            wait_until(lambda: driver.read().fault is not None, timeout_s=0.5)
            took.append(_latched_at(driver) - start - driver.statistics["echo_read_late_max_s"])
            stalled.append(driver.statistics["unjudged_cycles"] - unjudged)
            assert driver.read().fault.startswith("node 4 (elbow_flexion): no TPDO answered "
                                                  "SYNC"), driver.read().fault
    # Two periods, and the judging SYNC's own lateness (up to half a period: a later one is
    # not judged); a period this process itself was stalled in is not judged and adds one.
    # How late the console's reader thread read the echoes (measured) is the console's, not
    # the drive's: it is taken off above.
    late = [(t, s) for t, s in zip(took, stalled) if t > (2.5 + s) * 0.004]
    assert not late, [f"{t * 1e3:.1f} ms ({s} stalled)" for t, s in late]


@in_fresh_process
def test_a_joint_without_a_brake_falls_with_its_power_removed_and_the_stop_holds_it():
    with rig("exo6", q0_deg=ELBOW_P0_DEG, gravity_nm=-1.0) as (robot, driver, drives, _):
        assert driver.unbraked_joints == ("wrist_flexion",)
        driver.enable()
        before = [d.position_counts for d in drives]
        driver.disable()                                   # the end of a category 1 stop
        time.sleep(0.3)
        after = [d.position_counts for d in drives]
        braked = [j for j, d in enumerate(drives) if d.brake]
        states = [d.state for d in drives]
        assert states[WRIST] is cia402.State.OPERATION_ENABLED, (states, driver.faults)
        assert all(states[j] is cia402.State.SWITCH_ON_DISABLED for j in braked), states
        assert np.abs(np.subtract(after, before)).max() <= 1, (before, after)   # none moved
        drives[WRIST].lose_enable()                        # its power goes anyway (STO)
        time.sleep(0.2)
        fell_deg = math.degrees(driver.units.q_from_counts(
            [d.position_counts for d in drives])[WRIST] - driver.units.q_from_counts(after)[WRIST])
        assert fell_deg < -5, fell_deg                      # 1 N·m on 0.05 kg·m²: it falls
        assert all(abs(drives[j].position_counts - after[j]) <= 1 for j in braked), after


@in_fresh_process
def test_the_supervisors_emergency_stop_holds_the_unbraked_joint_that_would_fall_powered():
    """The stop plan through the real controller and supervisor: an emergency stop brakes, then
    removes power (category 1) from the braked joints; the wrist, which has no brake and would
    fall (0.2 N·m of weight: 4 rad/s² on its 0.05 kg·m², 10° in 0.3 s), stays powered and held
    where it stopped."""
    with rig("exo6", q0_deg=ELBOW_P0_DEG, gravity_nm=-0.2) as (robot, driver, drives, _):
        driver.enable()
        ctl, heartbeat = controller_for(robot, driver)

        def on_tick(tick, t_s):
            heartbeat.beat()
            if tick == 100:
                ctl.request_stop("test: emergency stop", emergency=True)

        motion = stroke_motion(driver.period_s, 0.0, 1.0, duration_s=4.0)
        with controller_priority():
            result = ctl.run(motion, on_tick=on_tick)
        assert result.emergency and result.recording.power_off_t_s is not None, result
        braked = [j for j, d in enumerate(drives) if d.brake]
        wait_until(lambda: all(drives[j].state is cia402.State.SWITCH_ON_DISABLED
                               for j in braked))
        held = drives[WRIST].position_counts
        time.sleep(0.3)                                      # would fall ~10° unpowered
        assert drives[WRIST].state is cia402.State.OPERATION_ENABLED, driver.faults
        assert abs(drives[WRIST].position_counts - held) <= 1, (held,
                                                                 drives[WRIST].position_counts)
        assert driver.unbraked_joints == ("wrist_flexion",)
