"""What the envelope reads of the robot and of the ROM profile, as Protocols.

The robot (:class:`app.kinematics.Robot`) and the ROM profile (:class:`app.trajectory.RomProfile`)
sit in layers above the envelope, and the safety's ``LimitedRobot`` describes a robot too, so the
envelope names here the part of them it reads; the safety's limits read the same ROM ranges.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class AnatomicalRobot(Protocol):
    """What :func:`anatomical_mapping` reads of a robot (an :class:`app.kinematics.Robot`, or
    the safety's ``LimitedRobot``)."""

    @property
    def dof(self) -> int: ...
    def anatomical_from_q(self, q: FloatArray) -> FloatArray: ...


class EnvelopeRobot(AnatomicalRobot, Protocol):
    """What :meth:`MotionEnvelope.for_rom` reads of a robot."""

    @property
    def joint_names(self) -> tuple[str, ...]: ...
    @property
    def humerus_twist(self) -> Callable[[FloatArray], FloatArray]: ...


RobotT = TypeVar("RobotT", bound=EnvelopeRobot)
_R_contra = TypeVar("_R_contra", bound=EnvelopeRobot, contravariant=True)


class RomRanges(Protocol):
    """A ROM profile's ranges and caps (an :class:`app.trajectory.RomProfile`, two layers
    above): anatomical ``lo``, ``hi`` (dof,) [rad], ``max_velocity`` [rad/s],
    ``max_acceleration`` [rad/s²], the humerus twist range [rad]. The safety's limits read it
    too."""

    @property
    def lo(self) -> ArrayLike: ...
    @property
    def hi(self) -> ArrayLike: ...
    @property
    def max_velocity(self) -> float: ...
    @property
    def max_acceleration(self) -> float: ...
    @property
    def twist_lo(self) -> float: ...
    @property
    def twist_hi(self) -> float: ...


class EnvelopeRom(RomRanges, Protocol[_R_contra]):
    """What :meth:`MotionEnvelope.for_rom` reads of a ROM profile on a robot of type
    ``_R_contra``: its ranges, and them in joint coordinates."""

    def q_bounds(self, robot: _R_contra) -> FloatArray: ...
