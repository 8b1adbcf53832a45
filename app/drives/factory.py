"""Building a ``CanopenDriver``: from the console's settings, or wired to simulated drives.

``canopen_driver_from_settings`` is the one line ``rehab serve --driver canopen`` needs: on
``socketcan`` it drives the real bus; on ``virtual`` (a bus that exists only inside this process)
it starts simulated drives on it, owned and closed by the driver. ``simulated_canopen_driver`` is
what ``rehab simulate --driver canopen`` and the tests use: the driver and the drives apart, so a
test can break a drive while the driver runs. Every frame between them is a real CAN frame.
"""

from __future__ import annotations

import uuid

from app.drives.driver import CanopenDriver
from app.drives.simulation import SimulatedDrives
from app.drives.site import DriveSite, load_site

BUS_PRIORITY = 30     # above the controller thread (the session worker runs it at 20)
# Simulated drives share this process's interpreter lock with the driver: on a loaded machine
# they now and then answer a SYNC or two late, which real drives do not.
SIMULATED_MISSES_TOLERATED = 2
SIMULATED_CONFIRMATION = "simulation: the pose the simulated arm starts in"


def canopen_driver_from_settings(robot, *, interface: str = "socketcan", channel="can0",
                                 site: DriveSite | None = None,
                                 priority: int | None = BUS_PRIORITY, q0=None,
                                 reference: bool = True, stored_references=(),
                                 **drive_options) -> CanopenDriver:
    """The driver for ``robot`` as the settings say: ``interface`` 'socketcan' (``channel``
    can0, vcan0, ...: the drives on that bus) or 'virtual' (simulated drives started on
    ``channel``, joints at ``q0``, ``drive_options`` to each, closed with the driver; silent
    after 3 unanswered SYNCs). Either way the station's ``stored_references`` (rows of
    ``app.storage.drive_references``) are reused where the drives prove them valid
    (``driver.restore_references``); on 'virtual' the joints still unreferenced are then
    referenced at ``q0`` unless ``reference`` is False (the simulated drives power up with
    the driver, so a stored reference is never valid there). The bus threads run under
    SCHED_FIFO at ``priority`` where permitted. Not yet enabled."""
    if interface != "virtual":
        driver = CanopenDriver.connect(robot, interface=interface, channel=channel, site=site,
                                       priority=priority)
        _restore(driver, stored_references)
        return driver
    if q0 is None:
        q0 = robot.q_limits.mean(axis=0)
    driver, drives = simulated_canopen_driver(robot, channel=channel, site=site, q0=q0,
                                              priority=priority, reference=False,
                                              missed_syncs_tolerated=SIMULATED_MISSES_TOLERATED,
                                              **drive_options)
    driver.owned.append(drives)
    _restore(driver, stored_references)
    if reference and not all(driver.referenced):
        driver.reference(q0, by_whom=SIMULATED_CONFIRMATION)
    return driver


def _restore(driver: CanopenDriver, stored) -> None:
    try:
        driver.restore_references(stored)
    except BaseException:
        driver.close()
        raise


def simulated_canopen_driver(robot, *, channel=None, interface: str = "virtual",
                             site: DriveSite | None = None, q0=None,
                             priority: int | None = BUS_PRIORITY,
                             missed_syncs_tolerated: int = 0, reference: bool = True,
                             tx_queue_frames: int | None = None, **drive_options
                             ) -> tuple[CanopenDriver, SimulatedDrives]:
    """Simulated drives for ``robot`` and a CanopenDriver on their bus, not yet enabled.

    channel: the bus (a fresh unique virtual channel by default); interface 'virtual' or
    'socketcan' (e.g. channel 'vcan0'); site: defaults to models/drives/<robot>.toml; q0: the
    joints' start pose [rad] (dof,), default the middle of the device limits; priority: the
    SCHED_FIFO priority of the bus threads on both sides, where the OS grants it;
    missed_syncs_tolerated, tx_queue_frames: see CanopenDriver.connect; reference: the
    incremental joints referenced at ``q0`` (the pose the simulated arm stands in, as a
    clinician would confirm it; False: left unhomed). Close both:
    ``driver.close(); drives.close()``.
    """
    site = site if site is not None else load_site(robot)
    if channel is None:
        channel = f"rehab-canopen-{uuid.uuid4().hex}"
    if q0 is None:
        q0 = robot.q_limits.mean(axis=0)
    drives = SimulatedDrives(site, interface=interface, channel=channel, q0=q0,
                             priority=priority, **drive_options)
    try:
        driver = CanopenDriver.connect(robot, interface=interface, channel=channel, site=site,
                                       priority=priority, tx_queue_frames=tx_queue_frames,
                                       missed_syncs_tolerated=missed_syncs_tolerated)
    except BaseException:
        drives.close()
        raise
    try:
        if reference:
            driver.reference(q0, by_whom=SIMULATED_CONFIRMATION)
    except BaseException:
        driver.close()
        drives.close()
        raise
        drives.close()
        raise
    return driver, drives
