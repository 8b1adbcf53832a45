"""Start-up of one drive, over SDO while it is NMT pre-operational; and the PDO map.

The PDO map (COB-IDs of the pre-defined connection set):

| PDO | COB-ID | transmission | content |
|---|---|---|---|
| RPDO1 | 0x200 + node | synchronous (applied at the next SYNC) | 0x607A target position, 0x60B2 torque offset, 0x6071 target torque |
| RPDO2 | 0x300 + node | event (applied on reception) | 0x6040 controlword |
| TPDO1 | 0x180 + node | every SYNC | 0x6041 statusword, 0x6061 mode display, 0x6064 position |
| TPDO2 | 0x280 + node | every SYNC | 0x606C velocity actual, 0x6077 torque actual |

The driver packs and unpacks these frames itself with the structs below (one place, shared with
the tests); the drives learn the map from the SDO writes here, as a real drive does.
"""

from __future__ import annotations

import math
import struct
import time

from app.motion.drivers import DriverFault
from app.drives import cia402 as od
from app.drives.site import DriveSite, JointDrive, interpolation_period

SYNC_COB_ID = 0x80
SYNCHRONOUS, EVENT = 1, 255
RPDO_LAYOUT = ((0x200, SYNCHRONOUS, (od.TARGET_POSITION, od.TORQUE_OFFSET, od.TARGET_TORQUE)),
               (0x300, EVENT, (od.CONTROLWORD,)))
TPDO_LAYOUT = ((0x180, SYNCHRONOUS, (od.STATUSWORD, od.MODES_DISPLAY, od.POSITION_ACTUAL)),
               (0x280, SYNCHRONOUS, (od.VELOCITY_ACTUAL, od.TORQUE_ACTUAL)))
TARGET = struct.Struct("<ihh")        # counts; per mille of rated torque (offset, target)
CONTROLWORD = struct.Struct("<H")
TPDO_STRUCTS = (struct.Struct("<Hbi"), struct.Struct("<ih"))


def cob_id(base: int, node_id: int) -> int:
    return base + node_id


_DISABLE_TIMEOUT_S = 0.5


def configure_drive(node, drive: JointDrive, site: DriveSite, *, limit_counts: tuple[int, int]
                    ) -> str | None:
    """NMT pre-operational, check the drive, write heartbeats, limits, reactions, the
    following-error window, the drive profile's unit objects and limits, CSP and the PDO map,
    each read back; the target set to where the
    drive stands (0x607A = 0x6064), so nothing moves it when NMT starts it.

    ``node`` is a canopen RemoteNode; ``limit_counts`` the software position limits (0x607D)
    in counts. Raises DriverFault naming the node and the joint when the drive is not fit.
    Returns a message when the drive was found powered (left enabled by an earlier run or
    another master): it is then stopped where it stands and left switch on disabled, and the
    start-up must be refused (the caller raises once every drive is configured).
    """
    name = f"node {drive.node_id} ({drive.joint})"
    node.nmt.state = "PRE-OPERATIONAL"
    statusword = node.sdo[od.STATUSWORD].raw
    state = od.state_or_none(statusword)
    if state is None:
        raise DriverFault(f"{name}: statusword 0x{statusword:04X} is no CiA 402 state")
    # Before anything else: hold where it stands (a drive left in CSP follows 0x607A).
    node.sdo[od.TARGET_POSITION].raw = node.sdo[od.POSITION_ACTUAL].raw
    device_type = node.sdo[od.DEVICE_TYPE].raw
    if device_type & 0xFFFF != od.PROFILE_402:
        raise DriverFault(f"{name}: device type 0x{device_type:08X} is not a CiA 402 drive")
    if not node.sdo[od.SUPPORTED_DRIVE_MODES].raw & od.CSP_SUPPORTED_BIT:
        raise DriverFault(f"{name}: the drive does not support cyclic synchronous position")
    rated_mnm = node.sdo[od.MOTOR_RATED_TORQUE].raw
    site_mnm = drive.units.rated_torque_nm * 1000.0
    if abs(rated_mnm - site_mnm) > 0.5:
        raise DriverFault(f"{name}: motor rated torque (0x6076) is {rated_mnm} mN·m, the site "
                          f"file says {site_mnm:g} mN·m; torques would be wrong")
    node.sdo[od.HEARTBEAT_CONSUMER][1].raw = ((site.master_node_id << 16)
                                              | site.master_heartbeat_timeout_ms)
    node.sdo[od.HEARTBEAT_PRODUCER].raw = site.drive_heartbeat_ms
    node.sdo[od.SOFTWARE_POSITION_LIMIT][1].raw = limit_counts[0]
    node.sdo[od.SOFTWARE_POSITION_LIMIT][2].raw = limit_counts[1]
    counts_per_rad = drive.units.counts_per_rad
    window = (0xFFFFFFFF if not math.isfinite(site.following_error_window)
              else math.ceil(site.following_error_window * counts_per_rad))
    value, index = interpolation_period(site.period_s)
    for what, (obj, sub), wanted in (
            ("quick-stop option", (od.QUICK_STOP_OPTION, None), od.QUICK_STOP_THEN_DISABLE),
            ("quick-stop deceleration", (od.QUICK_STOP_DECELERATION, None),
             math.ceil(site.quick_stop_decel * counts_per_rad)),
            ("abort connection option", (od.ABORT_CONNECTION_OPTION, None),
             od.ABORT_CONNECTION_FAULT),
            ("fault reaction option", (od.FAULT_REACTION_OPTION, None),
             od.FAULT_REACTION_QUICK_STOP_RAMP),
            ("error behaviour", (od.ERROR_BEHAVIOUR, 1), od.COMMUNICATION_ERROR_PRE_OPERATIONAL),
            ("following error window", (od.FOLLOWING_ERROR_WINDOW, None), window),
            ("following error time out", (od.FOLLOWING_ERROR_TIMEOUT, None),
             site.following_error_timeout_ms),
            ("interpolation period value", (od.INTERPOLATION_PERIOD, 1), value),
            ("interpolation period index", (od.INTERPOLATION_PERIOD, 2), index)):
        _write_checked(node, name, what, obj, sub, wanted)
    if site.profile is not None:        # the vendor's units and limits
        for obj, wanted in site.profile.values(drive.units, site.max_velocity,
                                               site.max_acceleration):
            _write_checked(node, name, f"{site.profile.name} profile: {obj.name}", obj.index,
                           obj.subindex, wanted)
    found = None
    if state in (od.State.OPERATION_ENABLED, od.State.QUICK_STOP_ACTIVE, od.State.SWITCHED_ON,
                 od.State.READY_TO_SWITCH_ON):
        found = (f"{name}: found {state.value} at start-up (statusword "
                 f"{od.describe_statusword(statusword)}), left powered by an earlier run or "
                 "another master; stopped where it stood (quick stop)")
        _disable_in_place(node, name)
    _write_checked(node, name, "mode of operation", od.MODES_OF_OPERATION, None,
                   od.CYCLIC_SYNCHRONOUS_POSITION)
    _map(node.rpdo, RPDO_LAYOUT, node.id)
    _map(node.tpdo, TPDO_LAYOUT, node.id)
    node.sdo[od.TARGET_POSITION].raw = node.sdo[od.POSITION_ACTUAL].raw      # again, at last
    return found


def _write_checked(node, name: str, what: str, index: int, subindex, value: int) -> None:
    """Write an object over SDO and read it back: a drive that keeps another value (a
    vendor's range, a read-only object) is refused, naming the object and both values."""
    var = node.sdo[index] if subindex is None else node.sdo[index][subindex]
    var.raw = value
    got = var.raw
    if got != value:
        where = f"0x{index:04X}" + ("" if subindex is None else f":{subindex:02d}")
        raise DriverFault(f"{name}: {what} ({where}) reads back {got} after writing {value}")


def _disable_in_place(node, name: str) -> None:
    """A powered drive to switch on disabled without moving it: quick stop (its ramp from
    rest is no motion, and option code 2 ends in switch on disabled)."""
    node.sdo[od.CONTROLWORD].raw = od.Command.QUICK_STOP
    deadline = time.perf_counter() + _DISABLE_TIMEOUT_S
    while od.state_or_none(node.sdo[od.STATUSWORD].raw) is not od.State.SWITCH_ON_DISABLED:
        if time.perf_counter() > deadline:
            raise DriverFault(f"{name}: found powered at start-up and did not switch off "
                              f"within {_DISABLE_TIMEOUT_S:g} s of a quick stop")
        time.sleep(0.002)


def _map(pdos, layout, node_id: int) -> None:
    """Write ``layout`` into the PDOs ``pdos`` (node.rpdo or node.tpdo), disabling the rest."""
    pdos.read(from_od=True)            # the EDS's defaults: no SDO upload of every PDO
    for number, pdo in pdos.map.items():
        if number > len(layout):
            pdo.enabled = False
            continue
        base, transmission, objects = layout[number - 1]
        pdo.clear()
        for index in objects:
            pdo.add_variable(index)
        pdo.cob_id, pdo.trans_type = cob_id(base, node_id), transmission
        pdo.rtr_allowed, pdo.enabled = False, True
    pdos.save()
