"""The driver protocol, re-exported from :mod:`app.motion.drivers` (where it lives, below
control, safety, twin and drives, so none of them imports upward)."""

from app.motion.drivers import BlockDriver, Driver, DriverFault, JointState, JointStates

__all__ = ["BlockDriver", "Driver", "DriverFault", "JointState", "JointStates"]
