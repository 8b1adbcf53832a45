"""The assist reference's progress along the planned path: it waits for the patient.

Within a repetition the reference is the planned motion at a path index ``p``, never a new
pose. The path advances at a rate ``r`` (0..1 planned set-points a tick): ``p`` is the whole
part of the path travelled, ``Σ r``, and the reference sends the planned row ``plan.q[p]`` with
the velocity of the scaled motion ``r · plan.qd[p]`` and its acceleration ``r² · plan.qdd[p] +
ṙ · plan.qd[p]``. Every ``DECISION_S`` the rate is aimed at 1 (the planned rate) or at 0 (hold)
and moves there at ``1 / RATE_RAMP_S`` a second, so the reference never starts or stops with a
jump of velocity that the impedance would turn into a jerk of the arm.

It aims at 0 while the patient *lags*: the measured pose is more than ``wait_band_deg`` from
``plan[p]`` at some joint and behind it along the path's direction (the path from the last of
its poses at least ``_DIRECTION_DEG`` from ``plan[p]``, within ``_LOOKBACK_S``: so at a turning
point it is the way in, and a patient short of the turn is waited for). A patient who leads
does not make it wait; the impedance pulls him back as before. Waiting is bounded: after
``wait_max_s`` of deciding to hold in one repetition the robot *completes* it: the assistance
ramps to full over ``COMPLETION_RAMP_S`` while the reference holds (quasi-static, the arm drawn
to the reference without a jerk), then the rate returns to 1 to the repetition's end. A
repetition thus lasts at most its planned time + ``wait_max_s`` + ``COMPLETION_RAMP_S`` + the
rate's ramps.

Why no set-point can leave the envelope: each position is a row ``plan.q[p]`` of the planned
motion, ``p`` inside it, and the planned motion was checked against the envelope before the run;
its velocity is the planned one scaled by ``r`` ≤ 1, and its acceleration is at most the planned
one plus ``plan.qd / RATE_RAMP_S`` (67°/s² at a 20°/s cap). The supervisor still checks each
set-point, with that acceleration, at its tick.

Each decision reads only the last recorded sample before it. The tick-by-tick loop decides
window by window; a fast block driver runs a long block *ahead*, assuming each decision in it is
the first one's, then checks every decision against the samples the block measured and, at the
first that differs, rewinds the driver there and decides again
(:class:`app.interaction.schedule.Ahead`): the same decisions on the same samples, so the same
run, sample for sample, at the cost of a block per change of decision.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:                    # types only
    from app.control.controller import Motion

FloatArray = NDArray[np.float64]
# A progress's state (travelled, rate, waited, ramped), to restore a decision made ahead.
Snapshot = tuple[float, float, int, int]

DECISION_S = 0.02           # 50 decisions a second: well inside the patient's 200 ms reaction
COMPLETION_RAMP_S = 0.5
RATE_RAMP_S = 0.3           # the rate's way from 0 to 1 (or back)
_LOOKBACK_S = 5.0           # how far back the path's direction is looked for
_DIRECTION_DEG = 1.0
_ACCELERATION_USE = 0.95    # of the commanded acceleration cap, for the rate's changes


class Step(NamedTuple):
    """One window's progress, per tick (k,): the planned row ``index``, the ``rate`` (planned
    set-points a tick) and its change a tick ``rate_change``; ``full``: the robot completes
    the repetition at full assistance (ramped in while the reference holds)."""

    index: NDArray[np.intp]  # type: ignore[assignment]  # the field shadows tuple.index
    rate: FloatArray
    rate_change: FloatArray
    full: bool = False


class Progress:
    """The reference's progress through one repetition of ``q_plan`` ((n, dof) [rad]) from
    index ``start`` to ``end``, deciding ``decision_ticks`` at a time; ``wait_ticks``: the
    repetition's budget of holding decisions (0: the clock); ``band_rad``: the tracking band;
    ``rate``: the rate it starts at (the previous repetition's)."""

    def __init__(self, motion: Motion, start: int, end: int, *, wait_ticks: int,
                 band_rad: float, decision_ticks: int, ramp_ticks: int, rate_ramp_ticks: int,
                 lookback_ticks: int, period_s: float, qdd_max: ArrayLike | None = None,
                 rate: float = 1.0):
        self.q_plan, self.start, self.end = motion.q, start, end
        self._qd, self._qdd, self._period = motion.qd, motion.qdd, period_s
        self._qdd_max = None if qdd_max is None else _ACCELERATION_USE * np.asarray(qdd_max)
        self.travelled = 0.0             # path travelled since start [set-points]
        self.rate = float(rate)
        self.waited = 0                  # ticks decided to hold
        self.ramped = 0                  # ticks of the completion's ramp so far
        self._wait_ticks, self._band = wait_ticks, band_rad
        self._decision, self._ramp, self._lookback = decision_ticks, ramp_ticks, lookback_ticks
        self._rate_step = 1.0 / rate_ramp_ticks

    @classmethod
    def for_repetition(cls, motion: Motion, start: int, end: int, *, wait_max_s: float,
                       band_deg: float, period_s: float, qdd_max: ArrayLike | None = None,
                       rate: float = 1.0) -> Progress:
        """``motion``: q, qd, qdd (n, dof) at ``period_s``; ``qdd_max`` (dof,) [rad/s²]: the
        commanded acceleration cap the rate's changes keep within (None: no cap)."""
        return cls(motion, start, end, wait_ticks=round(wait_max_s / period_s),
                   period_s=period_s, qdd_max=qdd_max,
                   band_rad=math.radians(band_deg),
                   decision_ticks=max(1, round(DECISION_S / period_s)),
                   ramp_ticks=max(1, round(COMPLETION_RAMP_S / period_s)),
                   rate_ramp_ticks=max(1, round(RATE_RAMP_S / period_s)),
                   lookback_ticks=max(1, round(_LOOKBACK_S / period_s)), rate=rate)

    @property
    def p(self) -> int:
        return self.start + int(self.travelled)

    @property
    def done(self) -> bool:
        return self.p >= self.end

    @property
    def completing(self) -> bool:
        """The holding budget is spent: the robot completes the repetition."""
        return self._wait_ticks > 0 and self.waited >= self._wait_ticks

    @property
    def reads_lag(self) -> bool:
        """Whether the next decision reads the patient's lag (the reference may wait)."""
        return self._wait_ticks > 0 and not self.completing

    def snapshot(self) -> Snapshot:
        return (self.travelled, self.rate, self.waited, self.ramped)

    def restore(self, snapshot: Snapshot) -> None:
        self.travelled, self.rate, self.waited, self.ramped = snapshot

    def next_step(self, lagging: bool, chunk: int) -> Step:
        """The next decision's progress, ``lagging``: whether the patient lags (from the last
        measured pose, :meth:`lagging`; read only when :attr:`reads_lag`); a window at the
        planned rate with nothing to decide runs up to ``chunk`` ticks."""
        if self.completing and self.ramped < self._ramp:
            k = min(self._decision, self._ramp - self.ramped)
            self.ramped += k
            return self._go(0.0, k, full=True)
        if self._wait_ticks == 0 or self.completing:
            return self._go(1.0, chunk if self.rate == 1.0 else self._decision,
                            full=self.completing)
        if lagging:
            k = min(self._decision, self._wait_ticks - self.waited)
            self.waited += k
            return self._go(0.0, k)
        return self._go(1.0, self._decision)

    def _go(self, target: float, k: int, *, full: bool = False) -> Step:
        """Up to ``k`` ticks with the rate moving to ``target``, ending at the repetition's end."""
        if self.rate == target:
            rate, change = np.full(k, target), np.zeros(k)
            travelled = self.travelled + np.cumsum(rate)
            # the set-point sent at a tick is the row reached before it: the first is p
            index = self.start + np.floor(np.concatenate(((self.travelled,), travelled[:-1]))
                                          ).astype(np.intp)
        else:
            index, rate, change, travelled = self._ramp_rate(target, k)
        inside = int(np.searchsorted(index, self.end))
        if inside < k:                  # the repetition ends within the window
            k = inside
            rate, change, index = rate[:k], change[:k], index[:k]
            self.travelled = float(self.end - self.start)
        else:
            self.travelled = float(travelled[-1])
        self.rate = float(rate[-1]) if k else self.rate
        return Step(index, rate, change, full)

    def _ramp_rate(self, target: float, k: int
                   ) -> tuple[NDArray[np.intp], FloatArray, FloatArray, FloatArray]:
        """k ticks of the rate moving to ``target`` by at most ``1 / RATE_RAMP_S`` a second,
        and less where the change's acceleration ``ṙ · plan.qd`` with ``r² · plan.qdd`` would
        pass the cap (ṙ = 0 always fits: the plan is within it)."""
        index, rate = np.empty(k, np.intp), np.empty(k)
        travelled, r, done = np.empty(k), self.rate, self.travelled
        for i in range(k):
            p = min(self.start + int(done), len(self.q_plan) - 1)
            want = float(np.clip(target - r, -self._rate_step, self._rate_step))
            if self._qdd_max is not None:
                want = self._within_cap(want, r, p)
            r = min(1.0, max(0.0, r + want))
            index[i], rate[i] = p, r
            done += r
            travelled[i] = done
        return index, rate, np.diff(rate, prepend=self.rate), travelled

    def _within_cap(self, want: float, r: float, p: int) -> float:
        """The rate change a tick nearest ``want`` whose acceleration fits the cap at row p."""
        # the acceleration of a change ``want`` a tick is want / period · plan.qd
        qd, base = self._qd[p] / self._period, r ** 2 * self._qdd[p]
        moving = np.abs(qd) > 1e-12
        if not moving.any():
            return want
        cap = self._qdd_max
        assert cap is not None, "_ramp_rate asks only with a cap"
        room_hi, room_lo = cap - base, -cap - base
        bounds = np.stack((room_lo[moving] / qd[moving], room_hi[moving] / qd[moving]))
        lo, hi = bounds.min(axis=0).max(), bounds.max(axis=0).min()
        return float(np.clip(want, min(lo, 0.0), max(hi, 0.0)))

    def lagging(self, q_measured: FloatArray, p: int | None = None) -> bool:
        """Whether the patient at ``q_measured`` (dof,) lags the reference at path index ``p``
        (default the current one)."""
        p = self.p if p is None else p
        here = self.q_plan[p]
        ahead = here - q_measured
        if np.abs(ahead).max() <= self._band:
            return False
        back = self.q_plan[max(self.start, p - self._lookback):p + 1]
        far = np.flatnonzero(np.abs(back - here).max(axis=1) >= math.radians(_DIRECTION_DEG))
        if not len(far):
            return False                # the path has not moved yet: nothing to lag behind
        return float(ahead @ (here - back[far[-1]])) > 0.0
