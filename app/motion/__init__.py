"""Motion data at the bottom of the house: the driver protocol and measured joint state, the
recorded sample shape (channels named once) and the controller's messages. It imports nothing
of the application, so control, safety, twin, drives, sessions and storage can all use it."""

from app.motion.drivers import (BlockDriver, Driver, DriverFault, InteractionBlockDriver,
                                InteractionDriver, JointState, JointStates)
from app.motion.samples import (CHANNEL_NAMES, CHANNELS, MODES, PHASES, Channel, Sample,
                                SampleBlock, channel_values, edge_values, filled)

__all__ = ["BlockDriver", "CHANNELS", "CHANNEL_NAMES", "Channel", "Driver", "DriverFault",
           "InteractionBlockDriver", "InteractionDriver",
           "JointState", "JointStates", "MODES", "PHASES", "Sample", "SampleBlock", "channel_values",
           "edge_values", "filled"]
