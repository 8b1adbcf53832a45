"""Start-up over the virtual bus: every drive configured over SDO and in operation enabled (read
back from the drives), in CSP, holding where it stood; a drive in fault is not reset."""

import math

import numpy as np
import pytest

from app.control.driver import DriverFault
from app.drives import cia402
from app.drives.startup import SYNC_COB_ID
from tests.drives_rig import in_fresh_process, rig, wait_until


@in_fresh_process
def test_start_up_reaches_operation_enabled_on_every_joint_in_csp():
    with rig("exo6") as (robot, driver, drives, _):
        before = [d.position_counts for d in drives]
        state = driver.enable()
        assert state.fault is None and state.seq > 0
        for node in driver.nodes:                       # SDO uploads: the drives' own words
            statusword = node.sdo[cia402.STATUSWORD].raw
            assert cia402.state_from_statusword(statusword) is cia402.State.OPERATION_ENABLED
            assert node.sdo[cia402.MODES_DISPLAY].raw == cia402.CYCLIC_SYNCHRONOUS_POSITION
        assert [cia402.state_from_statusword(w) for w in driver.statuswords()] == \
            [cia402.State.OPERATION_ENABLED] * robot.dof          # and in TPDO1
        after = [d.position_counts for d in drives]
        assert np.abs(np.subtract(after, before)).max() <= 1     # enabling did not move it
        assert state.q == pytest.approx(robot.q_limits.mean(axis=0), abs=1e-5)


@in_fresh_process
def test_start_up_writes_limits_heartbeats_interpolation_period_and_the_pdo_map():
    with rig("exo6") as (robot, driver, drives, _):
        driver.enable()
        ends = driver.units.counts_from_q(robot.q_limits)
        for j, node in enumerate(driver.nodes):
            sdo = node.sdo
            limits = (sdo[cia402.SOFTWARE_POSITION_LIMIT][1].raw,
                      sdo[cia402.SOFTWARE_POSITION_LIMIT][2].raw)
            assert limits == (min(ends[:, j]), max(ends[:, j]))
            assert sdo[cia402.HEARTBEAT_PRODUCER].raw == 10
            assert sdo[cia402.HEARTBEAT_CONSUMER][1].raw == (127 << 16) | 100
            assert (sdo[cia402.INTERPOLATION_PERIOD][1].raw,
                    sdo[cia402.INTERPOLATION_PERIOD][2].raw) == (4, -3)
            assert sdo[cia402.QUICK_STOP_OPTION].raw == 2
            assert [sdo[0x1A00][k].raw for k in range(4)] == [3, 0x60410010, 0x60610008,
                                                               0x60640020]
            assert [sdo[0x1A01][k].raw for k in range(3)] == [2, 0x606C0020, 0x60770010]
            assert [sdo[0x1600][k].raw for k in range(4)] == [3, 0x607A0020, 0x60B20010,
                                                               0x60710010]
            assert [sdo[0x1601][k].raw for k in range(2)] == [1, 0x60400010]
            assert sdo[0x1800][1].raw == 0x40000180 + node.id        # valid, no RTR
            assert (sdo[0x1800][2].raw, sdo[0x1400][2].raw, sdo[0x1401][2].raw) == (1, 1, 255)


@in_fresh_process
def test_the_bus_carries_nmt_then_sdo_then_sync_at_the_control_rate():
    with rig("exo6", capture=True) as (robot, driver, drives, bus):
        driver.enable()
        wait_until(lambda: len(bus.of(SYNC_COB_ID)) > 100, timeout_s=2.0)
        frames = bus.frames
        first = {kind: next(i for i, (_, cob, data) in enumerate(frames) if match(cob, data))
                 for kind, match in (
                     ("pre-operational", lambda c, d: c == 0 and d[0] == 0x80),
                     ("sdo", lambda c, d: 0x600 < c < 0x680 and d[0] & 0xE0 == 0x20),  # writes
                     ("operational", lambda c, d: c == 0 and d[0] == 0x01),
                     ("sync", lambda c, d: c == SYNC_COB_ID))}
        assert first["pre-operational"] < first["sdo"] < first["operational"] < first["sync"]
        nodes = {d[1] for _, c, d in frames if c == 0 and d[0] == 0x01}
        assert nodes == set(driver.site.node_ids)
        stamps = np.array([t for t, _ in bus.of(SYNC_COB_ID)])
        assert np.median(np.diff(stamps)) == pytest.approx(0.004, abs=2e-4)


@in_fresh_process
def test_a_drive_in_fault_at_start_up_is_refused_and_not_reset():
    with rig("exo6", capture=True) as (robot, driver, drives, bus):
        drives["wrist_flexion"].inject_fault(0x4310)
        with pytest.raises(DriverFault, match=r"node 6 \(wrist_flexion\)"):
            driver.enable()
        controlwords = [int.from_bytes(d, "little") for _, d in bus.of(0x300 + 6)]
        assert not any(word & 0x80 for word in controlwords)
        assert drives["wrist_flexion"].state is cia402.State.FAULT
        assert "EMCY 0x4310" in driver.read().fault


@in_fresh_process
def test_a_target_beyond_the_software_limits_is_a_drive_fault_not_a_silent_clamp():
    with rig("exo6", q0_deg=[-150, 99.9, 0, -52.5, -90, 90]) as (robot, driver, drives, _):
        state = driver.enable()
        lo, hi = driver.limit_counts[:, 1]
        q = state.q.copy()
        q[1] = robot.q_limits[1, 1] + math.radians(0.2)           # 0.2° past shoulder flexion
        for _ in range(30):
            driver.read()
            driver.command(q, np.zeros(robot.dof))
            driver.sync()
        assert drives[1].target > hi                               # it was asked for more
        assert drives[1].position_counts <= hi                     # did not go past the limit
        assert drives[1].emcy_sent == [0x8612]                     # and said so: a fault
        wait_until(lambda: "node 2 (shoulder_flexion): EMCY 0x8612 (reference limit)"
                   in (driver.read().fault or ""))
