"""A run's interaction commands, repetition by repetition: what the controller sends in a mode.

The controller takes the motion phase as :meth:`InteractionSchedule.windows`: consecutive
:class:`Window` s of reference set-points (checked by the supervisor, recorded as ``q_cmd``) and
their interaction commands, made as the loop reaches them. At each repetition's start
assist-as-needed adapts its assistance from the tracking error of the repetition just done; in
assist the reference waits for the patient (:mod:`app.interaction.progress`), so a repetition
takes as long as the patient needs, within the clinician's time limit. Windows depend only on
the plan and on the recorded samples before them, so a fast block driver that runs each window
as its blocks runs exactly the tick-by-tick run.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.interaction.modes import ModeSettings, damping_for, full_stiffness
from app.interaction.ahead import Ahead, Point
from app.interaction.progress import COMPLETION_RAMP_S, Progress, Step
from app.motion.interaction import InteractionCommand

if TYPE_CHECKING:                    # types only: the run-time imports stay as they were
    from app.control.controller import Motion
    from app.control.recording import Recording

FloatArray = NDArray[np.float64]
# The assistance's ramp: from (dof,), to (dof,), from which motion tick.
Level = tuple[FloatArray, FloatArray, int]

# The position servo carried the arm's weight before the motion phase; in assist the command
# hands that weight over to the patient and the assistance over this time, so a weak arm
# settles into its assistance instead of dropping.
HANDOVER_S = 0.5
# A change of assistance (a repetition's adapted level, the completion's full assistance) is
# ramped in over this time, so a fall in stiffness does not drop the arm nor a rise jerk it.
LEVEL_RAMP_S = COMPLETION_RAMP_S
CHUNK_TICKS = 4096          # a window that does not wait: as the motion's own windows


class Window(NamedTuple):
    """A stretch of the motion phase: the reference set-points q, qd, qdd ((k, dof) [rad,
    rad/s, rad/s²]) and the interaction command sent with them (each field (k, dof))."""

    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    command: InteractionCommand
    ahead: Ahead | None = None

    def used(self) -> int:
        """The ticks of the window that ran: all, unless a decision made ahead was wrong."""
        return len(self.q) if self.ahead is None or self.ahead.cut is None else self.ahead.cut

    def stands(self, first: int, q_block: FloatArray, q_before: FloatArray | None) -> int:
        """How many of the ticks from ``first`` that a block ran (its measured q (n, dof); the
        sample before it ``q_before``) stand (:meth:`app.interaction.ahead.Ahead.stands`)."""
        return len(q_block) if self.ahead is None else self.ahead.stands(first, q_block,
                                                                         q_before)


class InteractionSchedule:
    """Commands for ``motion`` (q, qd, qdd (n, dof)) in the ``settings``' mode. ``boundaries``:
    the plan's ticks where repetitions start (0 first); ``torque_limit_nm``, ``inertia_kg_m2``
    (dof,) size the assistance; ``assistance`` (dof,) 0..1 carries the level from a previous
    session (default ``assist_initial``); ``arm_weight``: q (n, dof) -> the arm's weight
    (n, dof) [N·m], for the hand-over; ``period_s``: the control period; ``qdd_max`` (dof,)
    [rad/s²]: the supervisor's commanded acceleration cap, which a waiting reference's changes
    of rate keep within."""

    def __init__(self, settings: ModeSettings, motion: Motion, *, boundaries: Iterable[int],
                 torque_limit_nm: ArrayLike, inertia_kg_m2: ArrayLike,
                 arm_weight: Callable[[FloatArray], FloatArray], period_s: float,
                 assistance: ArrayLike | None = None, qdd_max: ArrayLike | None = None):
        if not settings.interactive:
            raise ValueError("a schedule is for an interaction mode")
        self.settings, self.motion, self.period_s = settings, motion, float(period_s)
        self.qdd_max = qdd_max
        n, dof = motion.q.shape
        self.boundaries = sorted({0, *(int(b) for b in boundaries if 0 < b < n)})
        self._k_full = full_stiffness(torque_limit_nm)
        self._inertia = np.asarray(inertia_kg_m2, float)
        level = settings.assist_initial if assistance is None else assistance
        self.assistance = np.clip(np.broadcast_to(np.asarray(level, float), (dof,)), 0.0,
                                  settings.assist_max).copy()
        # one JSON object a repetition: tick, assistance, tracking, duration, waits
        self.history: list[dict[str, Any]] = []
        self._start_pose = motion.q[0].copy()
        self._full = np.ones(dof)
        self._waits = settings.mode == "assist" and settings.wait_max_s > 0
        self._ramp_ticks = max(1, round(LEVEL_RAMP_S / period_s))
        self._level: Level = (self.assistance, self.assistance, 0)     # from, to, from which tick
        ticks = max(1, round(HANDOVER_S / period_s))
        # only assist hands over: in transparent and resist the patient carries the arm
        # from the start (a patient who cannot is stopped by the supervisor as it sags)
        ramp = np.clip(1.0 - np.arange(min(ticks, n)) / ticks, 0.0, 1.0)[:, None]
        self._handover = (ramp * arm_weight(motion.q[:len(ramp)]) if settings.mode == "assist"
                          else np.zeros((0, dof)))

    def next_boundary(self, tick: int) -> int:
        """The first boundary after plan tick ``tick`` (the motion's length when none)."""
        return next((b for b in self.boundaries if b > tick), len(self.motion.q))

    def begin_repetition(self, tick: int, q_cmd: FloatArray, q: FloatArray) -> None:
        """Repetition starting at plan tick ``tick``; q_cmd, q ((m, dof) [rad]): the previous
        repetition's recorded reference and measured angles (empty for the first). At the
        motion's end (``tick`` = its length) it only adapts: :attr:`assistance` is then the
        level for the next session."""
        s = self.settings
        if len(q):
            error_deg = np.degrees(np.sqrt(np.mean((q_cmd - q) ** 2, axis=0)))
            self.history[-1]["tracking_rms_deg"] = error_deg.tolist()
            if s.mode == "assist":
                self.assistance = np.clip(s.forgetting_factor * self.assistance
                                          + s.learning_gain_per_deg * error_deg, 0.0,
                                          s.assist_max)
        if tick < len(self.motion.q):
            self.history.append({"tick": int(tick), "assistance": self.assistance.tolist(),
                                 "tracking_rms_deg": None, "duration_s": None,
                                 "waited_s": 0.0, "completed_by_robot": False})

    def windows(self, recording: Recording, *,
                ahead_ticks: int | None = None) -> Iterator[Window]:
        """The motion phase's windows, each made when asked for, from the samples ``recording``
        (:class:`app.control.recording.Recording`) holds by then; repetitions begin (and the
        assistance adapts) as the reference reaches them, and once more at the end.
        ``ahead_ticks``: a fast block driver's windows, up to that many ticks of decisions made
        ahead, which :meth:`Window.stands` checks against the block's samples (None: one
        decision a window, the tick-by-tick loop)."""
        n, rows = len(self.motion.q), recording.n
        tick, rate = 0, 1.0                 # motion ticks sent so far; the path's rate
        for start in self.boundaries:
            self.begin_repetition(start, recording.q_cmd[rows:], recording.q[rows:])
            if start == 0:                  # the first level at once (the weight hands over)
                self._level = (self.assistance, self.assistance, tick)
            else:
                self._level_to(self.assistance, tick)
            rows = recording.n
            progress = Progress.for_repetition(
                self.motion, start, self.next_boundary(start),
                wait_max_s=self.settings.wait_max_s if self._waits else 0.0,
                band_deg=self.settings.wait_band_deg, period_s=self.period_s,
                qdd_max=self.qdd_max, rate=rate)
            first = tick
            while not progress.done:
                window = self._decide(progress, recording.last_q(), tick, ahead_ticks)
                yield window
                tick += window.used()
            rate = progress.rate
            last = self.history[-1]
            last["duration_s"] = (tick - first) * self.period_s
            last["waited_s"] = progress.waited * self.period_s
            last["completed_by_robot"] = progress.completing
        self.begin_repetition(n, recording.q_cmd[rows:], recording.q[rows:])

    def _decide(self, progress: Progress, q_last: FloatArray | None, tick: int,
                ahead_ticks: int | None) -> Window:
        """The next window from motion tick ``tick``: one decision from ``q_last`` (the last
        measured pose, None: none yet), or with ``ahead_ticks`` as many as fit, each assuming
        the patient lags as at the first."""
        lagging = bool(progress.reads_lag and q_last is not None
                       and progress.lagging(q_last))
        points: list[Point] = []
        steps: list[Step] = []
        levels: list[FloatArray] = []
        offset = 0
        limit = CHUNK_TICKS if ahead_ticks is None else ahead_ticks
        while not progress.done and offset < limit:
            points.append(Point(offset, progress.p, progress.snapshot(), self._level,
                                progress.reads_lag, lagging))
            step = progress.next_step(lagging, limit - offset)
            if step.full and self._level[1] is not self._full:
                self._level_to(self._full, tick + offset)
            steps.append(step)
            levels.append(self._levels(tick + offset, len(step.index)))
            offset += len(step.index)
            if ahead_ticks is None:
                break
        step = steps[0] if len(steps) == 1 else Step(
            np.concatenate([s.index for s in steps]), np.concatenate([s.rate for s in steps]),
            np.concatenate([s.rate_change for s in steps]))
        level = levels[0] if len(levels) == 1 else np.concatenate(levels)
        return self._window(step, tick, level)._replace(ahead=Ahead(points, progress, self))

    def _window(self, step: Step, tick: int, levels: FloatArray) -> Window:
        """The window of ``step`` (:class:`app.interaction.progress.Step`) from motion tick
        ``tick`` at the assistance ``levels`` (k, dof): planned rows, at the rate's scaled
        velocity and acceleration."""
        m, index, k = self.motion, step.index, len(step.index)
        if (step.rate[0] == 1.0 and step.rate[-1] == 1.0 and not step.rate_change.any()
                and index[-1] - index[0] == k - 1):
            q, qd, qdd = (a[index[0]:index[0] + k] for a in (m.q, m.qd, m.qdd))
        else:
            rate, change = step.rate[:, None], step.rate_change[:, None] / self.period_s
            q, qd_plan = m.q[index], m.qd[index]
            qd, qdd = rate * qd_plan, rate ** 2 * m.qdd[index] + change * qd_plan
        return Window(q, qd, qdd, self._command(q, qd, tick, k, levels))

    def _level_to(self, level: FloatArray, tick: int) -> None:
        """Ramp the assistance from where it is at ``tick`` to ``level`` (dof,)."""
        self._level = (self._levels(tick, 1)[0], level, tick)

    def _levels(self, tick: int, k: int) -> FloatArray:
        """The assistance at motion ticks tick..tick+k-1 (k, dof)."""
        before, after, since = self._level
        share = np.clip((tick - since + 1 + np.arange(k)) / self._ramp_ticks, 0.0, 1.0)
        levels: FloatArray = before + (after - before) * share[:, None]
        return levels

    def _command(self, q: FloatArray, qd: FloatArray, tick: int, k: int,
                 level: FloatArray) -> InteractionCommand:
        """The interaction rows for reference rows q, qd ((k, dof)) at motion ticks
        tick..tick+k-1; ``level``: the assistance, (dof,) or (k, dof)."""
        s, dof = self.settings, q.shape[1]
        zeros = np.zeros((k, dof))
        feed = zeros.copy()
        if tick < len(self._handover):
            part = self._handover[tick:tick + k]
            feed[:len(part)] = part
        if s.mode == "transparent":
            return InteractionCommand(q, qd, zeros, zeros, feed)
        if s.mode == "assist":
            stiffness = np.broadcast_to(level * self._k_full, (k, dof))
            return InteractionCommand(q, qd, stiffness.copy(),
                                      damping_for(stiffness, self._inertia), feed)
        return InteractionCommand(np.broadcast_to(self._start_pose, (k, dof)).copy(), zeros,
                                  np.full((k, dof), s.resist_stiffness_nm_rad),
                                  np.full((k, dof), s.resist_damping_nm_s_rad), feed)

    def command(self, start: int, stop: int) -> InteractionCommand:
        """The rows for motion ticks start..stop-1 ((k, dof) each) of a reference that follows
        the clock at the current assistance (the benchmark's tick cost)."""
        m = self.motion
        return self._command(m.q[start:stop], m.qd[start:stop], start, stop - start,
                             self.assistance)

    def mean_assistance(self) -> float:
        """The run's assistance: the mean level over its repetitions and joints (0..1)."""
        if self.settings.mode != "assist" or not self.history:
            return 0.0
        return float(np.mean([h["assistance"] for h in self.history]))
