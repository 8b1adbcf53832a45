"""Pacing a loop to the wall clock: sleep until just before each deadline, then spin.

Deadlines are absolute (``start + k · period`` on ``time.perf_counter``), so lateness never
accumulates into drift. ``time.sleep`` wakes up to ~0.1 ms late on Linux and, in a process with
other busy Python threads, must then win the GIL back (up to ``sys.getswitchinterval()``); the
last ``spin_s`` before a deadline are spun instead. A caller more than a whole period late has
missed deadlines: :meth:`WallClockPacer.wait` returns how many, so the twin can step the physics
through them (the arm does not stop when the controller is late), and counts an overrun.

The kernel may still let a waking thread wait for a CPU behind a busy one for a millisecond or
more; :func:`realtime_priority` runs the calling thread under ``SCHED_FIFO`` where permitted
(Linux, root or CAP_SYS_NICE), which is what real-time control loops do.
"""

from __future__ import annotations

import contextlib
import os
import time
from typing import NamedTuple
from collections.abc import Iterator

import numpy as np


class PacingStats(NamedTuple):
    """Over the last ``n`` periods: period error |actual - nominal| and lateness (wake time -
    deadline), p50 / p99 / max [s]; ``overruns``: waits that found deadlines already missed."""

    n: int
    period_error_p50_s: float
    period_error_p99_s: float
    period_error_max_s: float
    lateness_p50_s: float
    lateness_p99_s: float
    lateness_max_s: float
    overruns: int


class WallClockPacer:
    """Paces a loop of period ``period_s`` [s]; keeps the last ``history`` wake times."""

    def __init__(self, period_s: float, *, spin_s: float = 2e-4, history: int = 1 << 16):
        self.period_s = float(period_s)
        self.spin_s = min(float(spin_s), self.period_s)
        self._wake = np.zeros(history)
        self._late = np.zeros(history)
        self._n = 0
        self._deadline: float | None = None
        self.overruns = 0

    def start(self) -> None:
        """The first deadline is one period from now; forgets the history."""
        self._deadline = time.perf_counter() + self.period_s
        self._n = 0
        self.overruns = 0

    def wait(self) -> int:
        """Return at the next deadline; 0 when on time, else the number of whole periods missed
        (their deadlines are skipped, and the call returns at once)."""
        if self._deadline is None:
            self.start()
        deadline, period = self._deadline, self.period_s
        now = time.perf_counter()
        missed = 0
        if now >= deadline + period:
            missed = int((now - deadline) // period)
            deadline += missed * period
            self.overruns += 1
        elif now < deadline:
            remaining = deadline - now - self.spin_s
            if remaining > 0:
                time.sleep(remaining)
            while time.perf_counter() < deadline:
                pass
            now = time.perf_counter()
        slot = self._n % len(self._wake)
        self._wake[slot] = now
        self._late[slot] = now - deadline
        self._n += 1
        self._deadline = deadline + period
        return missed

    def stats(self) -> PacingStats:
        """Statistics of the recorded periods (zeros before two waits)."""
        n = min(self._n, len(self._wake))
        if n < 2:
            return PacingStats(n, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, self.overruns)
        order = np.arange(self._n - n, self._n) % len(self._wake)
        wake, late = self._wake[order], self._late[order]
        error = np.abs(np.diff(wake) - self.period_s)
        p_err = np.percentile(error, [50, 99])
        p_late = np.percentile(late, [50, 99])
        return PacingStats(n - 1, float(p_err[0]), float(p_err[1]), float(error.max()),
                           float(p_late[0]), float(p_late[1]), float(late.max()), self.overruns)


@contextlib.contextmanager
def realtime_priority(priority: int = 20) -> Iterator[bool]:
    """Run the calling thread under SCHED_FIFO at ``priority`` inside the block, when the system
    permits it; yields whether it did. The previous policy is restored on exit. Threads started
    inside inherit the policy: start helper threads before."""
    try:
        previous = os.sched_getscheduler(0), os.sched_getparam(0)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, OSError):      # not Linux, or not permitted
        yield False
        return
    try:
        yield True
    finally:
        os.sched_setscheduler(0, previous[0], previous[1])
