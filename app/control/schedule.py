"""What the controller reads of an interaction schedule, as Protocols.

The schedule itself (:class:`app.interaction.InteractionSchedule`) sits a layer above control,
so the controller and the rehearsal describe here the part they call: the schedule's windows of
reference set-points with their interaction commands, its mode settings and its assistance.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:                    # types only: nothing imported at run time
    from app.control.recording import Recording
    from app.motion.interaction import InteractionCommand
    from app.safety import Supervisor


class ScheduleWindow(Protocol):
    """A stretch of the motion phase: reference set-points q, qd, qdd ((k, dof) [rad, rad/s,
    rad/s²]) and the interaction command sent with them (each field (k, dof))."""

    @property
    def q(self) -> NDArray[np.float64]: ...
    @property
    def qd(self) -> NDArray[np.float64]: ...
    @property
    def qdd(self) -> NDArray[np.float64]: ...
    @property
    def command(self) -> InteractionCommand: ...

    def stands(self, first: int, q_block: NDArray[np.float64],
               q_before: NDArray[np.float64] | None) -> int:
        """How many of the ticks from ``first`` that a block ran stand."""


class ScheduleSettings(Protocol):
    """The interaction mode's settings: its ``mode`` name (one of app.motion.MODES)."""

    @property
    def mode(self) -> str: ...

    def supervise(self, supervisor: Supervisor) -> None:
        """Set ``supervisor`` to this mode."""


class Schedule(Protocol):
    """An interaction schedule: the motion phase as windows decided from the recording."""

    @property
    def settings(self) -> ScheduleSettings: ...
    @property
    def assistance(self) -> NDArray[np.float64]: ...
    # the repetitions' records, JSON objects of mixed values (tick, levels, errors)
    @property
    def history(self) -> list[dict[str, Any]]: ...

    def windows(self, recording: Recording, *,
                ahead_ticks: int | None = None) -> Iterator[ScheduleWindow]:
        """The motion phase's windows, each decided when the loop reaches it."""

    def mean_assistance(self) -> float:
        """The mean assistance level over the run."""
