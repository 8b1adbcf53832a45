"""A latched drive fault stays latched, and no fault reset (controlword 0x0080) goes on the bus,
until the explicit resume; then motion can start again. A drive that stays silent cannot be
resumed."""

import time

import numpy as np
import pytest

from app.control.controller import Motion, MotionRefused
from app.control.driver import DriverFault
from app.drives import cia402
from app.safety.supervisor import ResumeRefused
from app.trajectory.quintic import Quintic
from tests.drives_rig import (
    ELBOW, ELBOW_P0_DEG, controller_for, controller_priority, in_fresh_process, rig, stroke_motion,
    wait_until)


def _fault_resets(bus, node_id):
    return [t for t, data in bus.of(0x300 + node_id)
            if int.from_bytes(data, "little") & cia402.Command.FAULT_RESET]


def _stopped_by(fault, robot, driver, drives):
    ctl, heartbeat = controller_for(robot, driver)
    motion = stroke_motion(driver.period_s, 0.0, 0.6, duration_s=4.0)

    def on_tick(tick, t_s):
        heartbeat.beat()
        if tick == 50:
            fault(drives[ELBOW])

    with controller_priority():
        result = ctl.run(motion, on_tick=on_tick)
    assert result.status == "aborted" and result.event.kind == "driver_fault"
    return ctl, heartbeat, motion


@in_fresh_process
def test_no_fault_reset_until_the_explicit_resume_then_motion_again():
    with rig("exo6", q0_deg=ELBOW_P0_DEG, capture=True) as (robot, driver, drives, bus):
        driver.enable()
        ctl, heartbeat, motion = _stopped_by(lambda d: d.inject_fault(0x2310), robot, driver,
                                             drives)
        time.sleep(0.2)                                   # 50 periods: nothing resets it
        node = driver.nodes[ELBOW]
        assert cia402.state_from_statusword(node.sdo[cia402.STATUSWORD].raw) is \
            cia402.State.FAULT
        assert "EMCY 0x2310" in driver.read().fault
        assert _fault_resets(bus, node.id) == []
        with pytest.raises(MotionRefused, match="resume explicitly"):
            ctl.run(motion, on_tick=lambda tick, t: heartbeat.beat())
        with pytest.raises(DriverFault, match="resume"):
            driver.enable()
        assert _fault_resets(bus, node.id) == []

        ctl.resume()                                      # the clinician's explicit resume
        wait_until(lambda: _fault_resets(bus, node.id))  # the listener reads on its own thread
        time.sleep(0.02)
        assert len(_fault_resets(bus, node.id)) == 1
        assert all(_fault_resets(bus, j.node_id) == [] for j in driver.site.joints
                   if j.node_id != node.id)               # only the drive in fault
        assert driver.read().fault is None
        assert drives[ELBOW].state is cia402.State.SWITCH_ON_DISABLED
        state = driver.enable()
        t = np.arange(0, 251) * driver.period_s                      # back to the start in 1 s
        back = Motion(*Quintic(state.q, np.radians(ELBOW_P0_DEG), 1.0).at(t))
        with controller_priority():
            result = ctl.run(back, on_tick=lambda tick, t: heartbeat.beat())
        assert result.status == "completed", result.stop_reason
        assert np.abs(result.recording.q[-1] - back.q[-1]).max() < np.radians(0.05)
        assert state.fault is None


@in_fresh_process
def test_a_drive_that_stays_silent_cannot_be_resumed():
    with rig("exo6", q0_deg=ELBOW_P0_DEG) as (robot, driver, drives, _):
        driver.enable()
        ctl, _, _ = _stopped_by(lambda d: d.kill(), robot, driver, drives)
        with pytest.raises(ResumeRefused, match=r"node 4 \(elbow_flexion\).*silent"):
            ctl.resume()
        assert "the fault reset did not clear it" in driver.read().fault
        wait_until(lambda: drives[0].state is cia402.State.SWITCH_ON_DISABLED)


@in_fresh_process
def test_two_fault_resets_in_a_row_the_first_while_the_cause_persists_the_second_clears():
    with rig("exo6", q0_deg=ELBOW_P0_DEG, capture=True) as (robot, driver, drives, bus):
        driver.enable()
        drives[ELBOW].inject_fault(0x4310, persist=True)   # over-temperature: it stays a while
        wait_until(lambda: driver.read().fault is not None)
        wait_until(lambda: drives[ELBOW].state is cia402.State.FAULT)
        driver.reset_fault()                               # the cause is still there
        fault = driver.read().fault
        assert "the fault reset did not clear it: still in fault: node 4" in fault, fault
        assert drives[ELBOW].state is cia402.State.FAULT, drives[ELBOW].state
        drives[ELBOW].clear_cause()                        # it cooled down
        driver.reset_fault()                               # the second reset
        assert driver.read().fault is None, (driver.read().fault, driver.faults)
        wait_until(lambda: drives[ELBOW].state is cia402.State.SWITCH_ON_DISABLED)
        wait_until(lambda: len(_fault_resets(bus, 4)) >= 2)    # the listener has its thread
        words = [int.from_bytes(d, "little") for _, d in bus.of(0x300 + 4)]
        resets = [k for k, w in enumerate(words) if w == cia402.Command.FAULT_RESET]
        assert len(resets) == 2 and all(words[k - 1] == 0x0000 for k in resets), words
        assert driver.enable().fault is None
        assert drives[ELBOW].state is cia402.State.OPERATION_ENABLED, drives[ELBOW].state
