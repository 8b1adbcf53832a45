"""Running motion: the driver protocol, the safety supervisor and the controller."""

from app.motion.drivers import Driver, DriverFault, JointState

__all__ = ["Driver", "DriverFault", "JointState"]
