"""Decisions made ahead: a fast block driver runs a waiting reference's decisions a block at a
time, then checks them.

The tick-by-tick loop makes each of the reference's decisions (:mod:`app.interaction.progress`)
from the last sample measured before it. A block driver cannot: the samples of a block exist
only once it ran. So a window of ``ahead_ticks`` is made assuming every decision in it reads the
patient's lag as the first did; once its block ran, :meth:`Ahead.stands` makes each decision
again from the sample the block measured before it, and at the first that differs restores the
reference's progress (and assistance) to that decision and says how many ticks stand: the
controller rewinds the driver there (the twin's rewind is exact) and asks for the next window,
which decides from the same sample as the tick-by-tick loop did. Decisions that read no lag
(the clock, the robot's completion) cannot differ.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:                    # the schedule imports this module
    from app.interaction.progress import Progress, Snapshot
    from app.interaction.schedule import InteractionSchedule, Level


class Point(NamedTuple):
    """A decision of a window made ahead: its tick in the window, the path index, the
    progress's and the assistance's state before it, whether it read the lag, and the lag it
    assumed."""

    offset: int
    p: int
    progress: Snapshot
    level: Level
    reads_lag: bool
    lagging: bool


class Ahead:
    """The decisions ``points`` of one window, of ``progress`` (its
    :class:`app.interaction.progress.Progress`) in ``schedule``."""

    def __init__(self, points: list[Point], progress: Progress, schedule: InteractionSchedule):
        self.points, self.progress, self.schedule = points, progress, schedule
        self.cut: int | None = None          # the window's tick where a decision was wrong

    def stands(self, first: int, q_block: NDArray[np.float64],
               q_before: NDArray[np.float64] | None) -> int:
        """Of the ticks ``first``..``first + n - 1`` a block ran (measured q (n, dof); the
        sample before the block ``q_before``), how many stand: all, or up to the first
        decision made ahead that the measured samples contradict (the progress is then back
        at that decision)."""
        n = len(q_block)
        for point in self.points[1:]:
            if not first <= point.offset < first + n or not point.reads_lag:
                continue
            q = q_before if point.offset == first else q_block[point.offset - first - 1]
            if q is None or self.progress.lagging(q, point.p) != point.lagging:
                self.progress.restore(point.progress)
                self.schedule._level = point.level
                self.cut = point.offset
                return point.offset - first
        return n
