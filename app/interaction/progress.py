"""The assist reference's progress along the planned path: it waits for the patient.

Within a repetition the reference is the planned motion at a path index ``p``, never a new
pose: every ``DECISION_S`` the reference either advances ``p`` one set-point a tick (the planned
rate, the planned velocity and acceleration) or holds at ``plan[p]`` (velocity and acceleration
0). It holds while the patient *lags*: the measured pose is more than ``wait_band_deg`` from
``plan[p]`` at some joint and behind it along the path's direction (the path from the last of
its poses at least ``_DIRECTION_DEG`` from ``plan[p]``, within ``_LOOKBACK_S``: so at a turning
point it is the way in, and a patient short of the turn is waited for). A patient who leads
does not make it wait; the impedance pulls him back as before. Holding is bounded: after
``wait_max_s`` of holding in one repetition the robot *completes* it: the assistance ramps to
full over ``COMPLETION_RAMP_S`` with the reference still held (quasi-static, so the arm is drawn
to the reference without a jerk), then the reference follows the clock at full assistance to
the repetition's end. A repetition thus lasts at most its planned time + ``wait_max_s`` +
``COMPLETION_RAMP_S``.

Why no set-point can leave the envelope: each one is a row ``plan[p]`` (q, and qd, qdd or zeros)
of the planned motion, ``p`` inside it; the planned motion was checked against the envelope
before the run, and a held row has zero velocity and acceleration, inside every cap. The
supervisor still checks each set-point at its tick.

The decision reads only the last recorded sample before the window, so a fast block driver
running each window as its blocks makes the same decisions as the tick-by-tick loop.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

DECISION_S = 0.02           # 50 decisions a second: well inside the patient's 200 ms reaction
COMPLETION_RAMP_S = 0.5
_LOOKBACK_S = 5.0           # how far back the path's direction is looked for
_DIRECTION_DEG = 1.0


class Step(NamedTuple):
    """One decision: hold (``advance`` False) or advance for ``ticks``; ``full``: at full
    assistance (the completion); ``ramp``: during the completion's ramp, the share of the way
    to full assistance reached after each of its ticks (ticks,), else None."""

    advance: bool
    ticks: int
    full: bool = False
    ramp: np.ndarray | None = None


class Progress:
    """The reference's progress through one repetition of ``q_plan`` ((n, dof) [rad]) from
    index ``start`` to ``end``, deciding ``decision_ticks`` at a time; ``wait_ticks``: the
    repetition's holding budget (0: the clock); ``band_rad``: the tracking band."""

    def __init__(self, q_plan: np.ndarray, start: int, end: int, *, wait_ticks: int,
                 band_rad: float, decision_ticks: int, ramp_ticks: int, lookback_ticks: int):
        self.q_plan, self.start, self.end = q_plan, start, end
        self.p = start
        self.waited = 0                  # ticks held so far
        self.ramped = 0                  # ticks of the completion's ramp so far
        self._wait_ticks, self._band = wait_ticks, band_rad
        self._decision, self._ramp, self._lookback = decision_ticks, ramp_ticks, lookback_ticks

    @classmethod
    def for_repetition(cls, q_plan, start: int, end: int, *, wait_max_s: float,
                       band_deg: float, period_s: float) -> Progress:
        return cls(q_plan, start, end, wait_ticks=round(wait_max_s / period_s),
                   band_rad=math.radians(band_deg),
                   decision_ticks=max(1, round(DECISION_S / period_s)),
                   ramp_ticks=max(1, round(COMPLETION_RAMP_S / period_s)),
                   lookback_ticks=max(1, round(_LOOKBACK_S / period_s)))

    @property
    def done(self) -> bool:
        return self.p >= self.end

    @property
    def completing(self) -> bool:
        """The holding budget is spent: the robot completes the repetition."""
        return self._wait_ticks > 0 and self.waited >= self._wait_ticks

    def next_step(self, q_measured: np.ndarray | None, chunk: int) -> Step:
        """The next window's decision from the last measured pose (None: none yet); an
        advancing window without waiting runs up to ``chunk`` ticks."""
        left = self.end - self.p
        if self._wait_ticks == 0:
            return self._advance(min(chunk, left))
        if self.completing:
            if self.ramped < self._ramp:
                k = min(self._decision, self._ramp - self.ramped)
                share = (self.ramped + 1 + np.arange(k)) / self._ramp
                self.ramped += k
                return Step(False, k, full=True, ramp=share)
            return self._advance(min(chunk, left), full=True)
        if q_measured is not None and self._lagging(q_measured):
            k = min(self._decision, self._wait_ticks - self.waited)
            self.waited += k
            return Step(False, k)
        return self._advance(min(self._decision, left))

    def _advance(self, k: int, *, full: bool = False) -> Step:
        self.p += k
        return Step(True, k, full=full)

    def _lagging(self, q_measured: np.ndarray) -> bool:
        ahead = self.q_plan[self.p] - q_measured
        if np.abs(ahead).max() <= self._band:
            return False
        here = self.q_plan[self.p]
        back = self.q_plan[max(self.start, self.p - self._lookback):self.p + 1]
        far = np.flatnonzero(np.abs(back - here).max(axis=1) >= math.radians(_DIRECTION_DEG))
        if not len(far):
            return False                # the path has not moved yet: nothing to lag behind
        return float(ahead @ (here - back[far[-1]])) > 0.0
