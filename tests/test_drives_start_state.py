"""What the console finds at start-up: a drive left in operation enabled is stopped where it
stands and the start-up refused, and no drive ever gets a target away from where it is
measured; an incremental axis that was never referenced is refused by ``enable()`` by name,
and referenced at a confirmed pose it starts where the arm stands."""

import struct

import numpy as np
import pytest

from app.control.driver import DriverFault
from app.drives import cia402
from tests.drives_rig import ELBOW_P0_DEG, in_fresh_process, rig

STALE_TARGET_COUNTS = 20_000       # the target a previous run left in every drive (1.2-4.4°)


def _targets(bus, node_id):
    """Every target position the drive was sent: RPDO1, and SDO downloads of 0x607A."""
    out = [struct.unpack("<i", d[:4])[0] for _, d in bus.of(0x200 + node_id)]
    for _, d in bus.of(0x600 + node_id):
        if d[0] & 0xE0 == 0x20 and d[1:4] == bytes([0x7A, 0x60, 0x00]):
            out.append(struct.unpack("<i", d[4:8])[0])
    return out


@in_fresh_process
def test_a_drive_left_enabled_never_receives_a_target_more_than_1_count_from_its_position():
    with rig("exo6", q0_deg=ELBOW_P0_DEG, capture=True,
             enabled_at_start_offset_counts=STALE_TARGET_COUNTS) as (robot, driver, drives, bus):
        before = [d.position_counts for d in drives]
        assert all(d.state is cia402.State.OPERATION_ENABLED for d in drives)
        with pytest.raises(DriverFault, match=r"node 1 \(shoulder_abduction\): found operation "
                           r"enabled at start-up .*stopped where it stood .*start-up refused"):
            driver.enable()
        assert all(d.state is cia402.State.SWITCH_ON_DISABLED for d in drives)
        state = driver.enable()                          # found switched off: starts
        assert state.fault is None
        driver.hold()
        for _ in range(25):
            driver.sync()
        after = [d.position_counts for d in drives]
        assert np.abs(np.subtract(after, before)).max() <= 1
        for j, drive in zip(driver.site.joints, drives):
            targets = _targets(bus, j.node_id)
            assert targets, j.joint
            assert max(abs(t - before[drives.drives.index(drive)]) for t in targets) <= 1, (
                j.joint, sorted(set(targets))[:5])
        assert state.q == pytest.approx(np.radians(ELBOW_P0_DEG), abs=1e-4)


@in_fresh_process
def test_an_unhomed_incremental_axis_is_refused_by_enable_naming_it():
    with rig("exo6", q0_deg=ELBOW_P0_DEG, capture=True, reference=False) as (
            robot, driver, drives, bus):
        assert all(d.position_counts == 0 for d in drives)        # counts from 0 at power-up
        with pytest.raises(DriverFault, match=r"node 1 \(shoulder_abduction\), node 2 "
                           r"\(shoulder_flexion\), .*node 6 \(wrist_flexion\): incremental "
                           r"encoder not referenced \(unhomed\)"):
            driver.enable()
        assert not any(c == 0 and d[0] == 0x01 for _, c, d in bus.frames)   # no NMT start
        assert not any(0x300 < c < 0x380 for _, c, d in bus.frames)          # no controlword
        offsets = driver.reference(np.radians(ELBOW_P0_DEG))     # the confirmed pose
        assert set(offsets) == set(robot.joint_names)
        state = driver.enable()
        assert state.q == pytest.approx(np.radians(ELBOW_P0_DEG), abs=1e-4)
        lo, hi = driver.limit_counts                  # the software limits, in referenced counts
        assert np.all((lo <= 0) & (0 <= hi))         # the power-up count 0 is the pose: inside
        with pytest.raises(DriverFault, match="before the first enable"):
            driver.reference(np.radians(ELBOW_P0_DEG))
