"""Start-up of one drive, over SDO while it is NMT pre-operational; and the PDO map.

The PDO map (COB-IDs of the pre-defined connection set):

| PDO | COB-ID | transmission | content |
|---|---|---|---|
| RPDO1 | 0x200 + node | synchronous (applied at the next SYNC) | 0x607A target position |
| RPDO2 | 0x300 + node | event (applied on reception) | 0x6040 controlword |
| TPDO1 | 0x180 + node | every SYNC | 0x6041 statusword, 0x6061 mode display, 0x6064 position |
| TPDO2 | 0x280 + node | every SYNC | 0x606C velocity actual, 0x6077 torque actual |

The driver packs and unpacks these frames itself with the structs below (one place, shared with
the tests); the drives learn the map from the SDO writes here, as a real drive does.
"""

from __future__ import annotations

import math
import struct

from app.motion.drivers import DriverFault
from app.drives import cia402 as od
from app.drives.site import DriveSite, JointDrive, interpolation_period

SYNC_COB_ID = 0x80
SYNCHRONOUS, EVENT = 1, 255
RPDO_LAYOUT = ((0x200, SYNCHRONOUS, (od.TARGET_POSITION,)),
               (0x300, EVENT, (od.CONTROLWORD,)))
TPDO_LAYOUT = ((0x180, SYNCHRONOUS, (od.STATUSWORD, od.MODES_DISPLAY, od.POSITION_ACTUAL)),
               (0x280, SYNCHRONOUS, (od.VELOCITY_ACTUAL, od.TORQUE_ACTUAL)))
TARGET = struct.Struct("<i")
CONTROLWORD = struct.Struct("<H")
TPDO_STRUCTS = (struct.Struct("<Hbi"), struct.Struct("<ih"))


def cob_id(base: int, node_id: int) -> int:
    return base + node_id


def configure_drive(node, drive: JointDrive, site: DriveSite, *, limit_counts: tuple[int, int]
                    ) -> None:
    """NMT pre-operational, check the drive, write heartbeats, limits, CSP and the PDO map.

    ``node`` is a canopen RemoteNode; ``limit_counts`` the software position limits (0x607D)
    in counts. Raises DriverFault naming the node and the joint when the drive is not fit.
    """
    name = f"node {drive.node_id} ({drive.joint})"
    node.nmt.state = "PRE-OPERATIONAL"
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
    node.sdo[od.QUICK_STOP_OPTION].raw = od.QUICK_STOP_THEN_DISABLE
    node.sdo[od.QUICK_STOP_DECELERATION].raw = math.ceil(site.quick_stop_decel
                                                         * drive.units.counts_per_rad)
    value, index = interpolation_period(site.period_s)
    node.sdo[od.INTERPOLATION_PERIOD][1].raw = value
    node.sdo[od.INTERPOLATION_PERIOD][2].raw = index
    node.sdo[od.MODES_OF_OPERATION].raw = od.CYCLIC_SYNCHRONOUS_POSITION
    _map(node.rpdo, RPDO_LAYOUT, node.id)
    _map(node.tpdo, TPDO_LAYOUT, node.id)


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
