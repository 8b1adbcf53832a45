"""Where a run's set-points come from: arrays made up front, or a trajectory sampled as it goes.

A 30-minute session is 1.8 million set-points at 1 kHz (260 MB of q, qd and qdd). Sampled in the
request, checked and shipped to the controller process and on to its rehearsal process, they
kept a session in ``pending`` for seconds. :class:`PlannedMotion` carries the trajectory's
quintic segments instead (kilobytes) and samples them a window of :data:`CHUNK_TICKS` at a time
as the loop reaches them, on the same grid as :func:`app.trajectory.sample_times`, bit for bit
(the grid is made by :func:`app.trajectory.piecewise.sample_window`, the segments evaluated by
the same :meth:`PiecewiseQuintic.channels`, and every process uses the same windows). So the
rehearsal and the real run command the same numbers.

What checks them: the segments were proven inside the envelope before the run was sent
(:func:`app.trajectory.validate` by exact segment extremes), and the supervisor checks every
set-point against the same envelope at its tick, before it is sent (angles, the humerus twist,
the caps, NaN): a set-point outside trips it there, in the rehearsal first.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from app.trajectory.piecewise import PiecewiseQuintic, sample_count, sample_window

if TYPE_CHECKING:                    # the controller imports this module
    from app.control.controller import Motion

CHUNK_TICKS = 4096        # set-points sampled at a time: a multiple of the block loop's 1024


class PlannedMotion:
    """``trajectory`` (:class:`PiecewiseQuintic`) at the control period ``period_s``."""

    def __init__(self, trajectory: PiecewiseQuintic, period_s: float):
        self.trajectory, self.period_s = trajectory, float(period_s)
        self.rate_hz = 1.0 / self.period_s
        self.n = sample_count(trajectory.duration_s, self.rate_hz)

    def __repr__(self) -> str:
        return f"PlannedMotion({self.trajectory!r}, {self.n} set-points)"

    def __reduce__(self) -> tuple[Callable[[NDArray[np.float64], NDArray[np.float64], float],
                                           PlannedMotion],
                                  tuple[NDArray[np.float64], NDArray[np.float64], float]]:
        # kilobytes across a pipe: the segments alone
        return (_planned, (self.trajectory.durations_s, self.trajectory.coefficients,
                           self.period_s))

    def window(self, start: int, stop: int) -> Motion:
        """Set-points ``start`` to ``stop`` (exclusive) as a ``Motion`` (q, qd, qdd (k, dof))."""
        from app.control.controller import Motion
        t = sample_window(self.trajectory.duration_s, self.rate_hz, start, min(stop, self.n))
        q, qd, qdd = (block.T for block in self.trajectory.channels(t))
        return Motion(q, qd, qdd)


def _planned(durations_s: NDArray[np.float64], coefficients: NDArray[np.float64],
             period_s: float) -> PlannedMotion:
    return PlannedMotion(PiecewiseQuintic(durations_s, coefficients), period_s)


def motion_length(motion: Motion | PlannedMotion) -> int:
    """Set-points in a ``Motion`` or a :class:`PlannedMotion`."""
    return motion.n if isinstance(motion, PlannedMotion) else len(motion.q)


def first_set_point(motion: Motion | PlannedMotion) -> NDArray[np.float64]:
    """The motion's first q (dof,) [rad]: where it starts."""
    if isinstance(motion, PlannedMotion):
        return np.array(motion.window(0, 1).q[0])
    return np.asarray(motion.q[0])


def motion_chunks(motion: Motion | PlannedMotion) -> Iterator[Motion]:
    """The motion as consecutive ``Motion`` windows: arrays as they are (one window), a
    :class:`PlannedMotion` :data:`CHUNK_TICKS` at a time, sampled when asked for."""
    if not isinstance(motion, PlannedMotion):
        yield motion
        return
    for start in range(0, motion.n, CHUNK_TICKS):
        yield motion.window(start, start + CHUNK_TICKS)
