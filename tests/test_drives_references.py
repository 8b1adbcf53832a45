"""Referenced offsets kept per station and reused only where safe: a reference confirmed at a
pose is stored (a real SQLite file) and a later driver on the same, still powered drives takes
it back and starts where the arm stands; after the drives lose power the stored offsets are
refused (fail closed), ``enable()`` naming each axis and why, until it is referenced again."""

import tempfile
import uuid
from pathlib import Path

import numpy as np
import pytest

from app.control.driver import DriverFault
from app.drives import CanopenDriver, SimulatedDrives
from app.drives.referencing import POWER_MARKER
from app.drives.site import load_site
from app.kinematics import load_robot
from app.storage import Storage, write_transaction
from app.storage import drive_references as store
from tests.drives_rig import ELBOW_P0_DEG, ELBOW_P1_DEG, TOLERATED, in_fresh_process


def _driver(robot, channel) -> CanopenDriver:
    return CanopenDriver.connect(robot, interface="virtual", channel=channel,
                                 missed_syncs_tolerated=TOLERATED)


def _keep(db, driver) -> None:
    """What the session manager does with the driver's report (app.sessions.recorder)."""
    with write_transaction(db):
        for axis in driver.reference_events:
            if not axis.restored:
                fields = axis.document()
                fields.pop("restored")
                store.record_reference(db, station="ward-3", robot="exo6", **fields)


@in_fresh_process
def test_a_stored_reference_is_reused_while_the_drives_keep_power_and_refused_after_a_loss():
    robot, site = load_robot("exo6"), load_site(load_robot("exo6"))
    channel = f"test-references-{uuid.uuid4().hex}"
    q0 = np.radians(ELBOW_P0_DEG)
    with tempfile.TemporaryDirectory() as directory:
        storage = Storage(Path(directory) / "console.db")
        storage.migrate()
        db = storage.connect()
        drives = SimulatedDrives(site, interface="virtual", channel=channel, q0=q0)
        first = _driver(robot, channel)
        try:
            assert first.restore_references(store.current_references(
                db, station="ward-3", robot="exo6")) == {
                j.joint: first.references[j.joint] for j in site.joints}
            assert not any(first.referenced)                  # nothing stored: unhomed
            with pytest.raises(DriverFault, match=r"incremental encoder not referenced"):
                first.enable()
            offsets = first.reference(q0, by_whom="user:clinician")
            markers = [d.node.sdo[POWER_MARKER].raw for d in drives]
            assert all(m != 0 for m in markers) and len(set(markers)) == len(markers)
            assert first.enable().q == pytest.approx(q0, abs=1e-4)
            _keep(db, first)
        finally:
            first.close()
        rows = store.current_references(db, station="ward-3", robot="exo6")
        assert [(r["joint"], r["referenced"], r["method"], r["by_whom"]) for r in rows] == [
            (j, True, "confirmed_pose", "user:clinician") for j in robot.joint_names]
        assert {r["joint"]: r["zero_offset_counts"] for r in rows} == offsets
        assert store.current_references(db, station="ward-4") == []      # per station

        # the same drives, still powered: a new driver (a console restarted) reuses them
        second = _driver(robot, channel)
        try:
            found = second.restore_references(rows)
            assert all(a.referenced and a.restored for a in found.values())
            assert second.reference_offsets_counts == offsets
            state = second.enable()
            assert state.q == pytest.approx(q0, abs=1e-4)     # where the arm stands
        finally:
            second.close()
        drives.close()

        # power lost: the drives boot again elsewhere, counting from 0
        drives = SimulatedDrives(site, interface="virtual", channel=channel,
                                 q0=np.radians(ELBOW_P1_DEG))
        third = _driver(robot, channel)
        try:
            found = third.restore_references(rows)
            assert not any(a.referenced for a in found.values())
            assert not any(third.referenced)
            with pytest.raises(DriverFault, match=r"node 1 \(shoulder_abduction\) \(the drive "
                               r"lost power since the reference of .*reference it again\).*"
                               r"incremental encoder not referenced \(unhomed\)"):
                third.enable()
            _keep(db, third)
            lost = store.current_references(db, station="ward-3", robot="exo6")
            assert all(not r["referenced"] and "lost power" in r["reason"] for r in lost)
            third.reference(np.radians(ELBOW_P1_DEG), by_whom="user:clinician")
            assert third.enable().q == pytest.approx(np.radians(ELBOW_P1_DEG), abs=1e-4)
        finally:
            third.close()
            drives.close()
            db.close()
