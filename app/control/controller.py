"""The controller: runs a checked motion on a driver at a fixed rate under the supervisor.

Every tick: read the measured state, let the supervisor check it with the set-points, send the
next set-points, record, and every ``publish_every`` ticks hand a snapshot to the subscriber
(recorder, live view). Motion starts from the measured pose: when the arm is elsewhere an
approach move (rest-to-rest quintic within the caps) is generated and checked first. A stop
request (from any thread) is read at the next tick. On a supervisor event or a stop request the
controller performs a supervised stop (:mod:`app.control.braking`): a protective stop brakes at
the device's stop deceleration to a hold within the limits, an emergency stop (asked for, or a
second request during a stop) brakes harder and removes power, and power goes at once when the
sensors or drive cannot be trusted. It never restarts by itself.

On a fast-mode :class:`BlockDriver` (the twin's dry run) the loop runs ``block_ticks`` ticks a
call and lets the supervisor check them together; when one trips, the driver is rewound to that
tick and the stop starts there, so the run is the tick-by-tick run sample for sample (tested).
Stop requests are then read once a block (a block of ``BLOCK_TICKS`` takes about 5 ms of wall
time).
"""

from __future__ import annotations

import math
import threading
from dataclasses import replace
import time
from typing import NamedTuple, cast
from collections.abc import Callable, Iterator

import numpy as np
from numpy.typing import NDArray

from app.control.braking import BackOff, StopOutcome, SupervisedStop
from app.control.motion_source import (PlannedMotion, first_set_point, motion_chunks,
                                       motion_length)
from app.motion.drivers import (BlockDriver, Driver, DriverFault, InteractionBlockDriver,
                                InteractionDriver, JointState, JointStates)
from app.control.recording import Recording
from app.control.schedule import Schedule, ScheduleWindow
from app.motion.samples import MODES, Sample, channel_values
from app.exceptions import MotionRefused
from app.motion.interaction import InteractionCommand
from app.safety import SafetyEvent, Supervisor
from app.trajectory.quintic import Quintic

APPROACH_TOLERANCE_RAD = math.radians(0.25)
# Ticks a fast block driver runs between supervisor checks: long enough that the supervisor's
# per-block cost is small beside the physics, short enough that a block is ~5 ms of wall time.
BLOCK_TICKS = 1024

FloatArray = NDArray[np.float64]


class Motion(NamedTuple):
    """Set-points at the control period: q (n, dof) [rad], qd [rad/s], qdd [rad/s²]."""

    q: FloatArray
    qd: FloatArray
    qdd: FloatArray


# A phase of a run: its index into PHASES and its set-points.
Phase = tuple[int, "Motion | PlannedMotion"]
# How a run's loop ended: status, stop reason, supervisor event.
LoopEnd = tuple[str, str | None, SafetyEvent | None]


class RunResult(NamedTuple):
    """How a run ended: status 'completed' | 'stopped' (by request) | 'aborted' (by the
    supervisor, or power removed by a fault while braking); the stop reason and supervisor
    event (the braking fault when a requested stop ended in one), if any; the recording;
    ``escalation``: the fault while braking that removed power; ``emergency``: the stop was an
    emergency stop (power removed)."""

    status: str
    stop_reason: str | None
    event: SafetyEvent | None
    recording: Recording
    wall_s: float
    stop_latency_s: float | None = None     # stop request -> the loop starting the stop
    escalation: SafetyEvent | None = None
    emergency: bool = False


class Heartbeat:
    """Console -> controller liveness: ``beat()`` from the console, ``age_s()`` in the loop."""

    def __init__(self, clock: Callable[[], float] = time.monotonic):
        self._clock = clock
        self._last = clock()

    def beat(self) -> None:
        self._last = self._clock()

    def age_s(self) -> float:
        return self._clock() - self._last

    def ages_s(self, t_s: FloatArray) -> FloatArray:
        """The age at each of a block's samples (driver clock ``t_s``): all read now."""
        return np.full(len(t_s), self.age_s())


class Controller:
    """Runs motions on ``driver`` under ``supervisor``."""

    def __init__(self, driver: Driver, supervisor: Supervisor, *, heartbeat: Heartbeat,
                 publish: Callable[[Sample], None] | None = None, publish_every: int = 10,
                 block_ticks: int = BLOCK_TICKS, back_off: BackOff | None = None):
        if supervisor.limits.dof != driver.dof:
            raise ValueError("the supervisor's limits and the driver have different joints")
        self.driver, self.supervisor, self.heartbeat = driver, supervisor, heartbeat
        self.publish, self.publish_every = publish, max(1, publish_every)
        self.block_ticks = max(1, int(block_ticks))
        self.back_off = back_off            # the spasm response; None: off
        self._stop, self._emergency = threading.Event(), threading.Event()
        self._stop_reason: str = "stop requested"
        self._emergency_reason: str | None = None
        self._stop_requested_at: float | None = None
        self._stop_seen_at: float | None = None
        # set by run(), declared here for the type checker (no value: nothing changes)
        self._stop_tick: int
        self._on_tick: Callable[[int, float], None] | None
        self._outcome: StopOutcome | None
        self._schedule: Schedule | None
        self._interacting: bool
        self._stopping = False
        self.running = False

    def request_stop(self, reason: str = "stop requested", *, emergency: bool = False) -> None:
        """Ask for a stop at the next tick, from any thread: a protective stop, or with
        ``emergency`` an emergency stop (brake at the emergency deceleration, then remove
        power; at once for category 0). A request while a stop is under way (asked for, or the
        supervisor's) escalates it to an emergency stop."""
        if emergency or self._stop.is_set() or self._stopping:
            if not self._emergency.is_set():
                self._emergency_reason = reason
                self._emergency.set()
        if not self._stop.is_set():
            self._stop_reason = reason
            self._stop_requested_at = time.perf_counter()
            self._stop.set()

    @property
    def stopping(self) -> bool:
        """A stop is under way (an ``on_tick`` subscriber is then called by the stop's ticks)."""
        return self._stopping

    def emergency_requested(self) -> bool:
        return self._emergency.is_set()

    # -- before any motion ----------------------------------------------------------------------
    def check_motion(self, motion: Motion | PlannedMotion, *, start_s: float = 0.0) -> None:
        """Refuse a motion with any set-point outside the supervisor's limits (angles, the
        humerus twist, the caps, NaN), naming the joint or quantity, the time, the value and
        the allowed range (:class:`LimitViolation`, from the one limit checker). A
        :class:`PlannedMotion` is not sampled here: its segments were proven inside by their
        exact extremes before it was sent, and the supervisor checks each of its set-points
        before it is sent."""
        if isinstance(motion, PlannedMotion):
            return
        t = start_s + np.arange(len(motion.q)) * self.driver.period_s
        self.supervisor.limits.envelope(self.supervisor.joint_names).check(
            t, motion.q, motion.qd, motion.qdd)

    def approach(self, q_from: FloatArray, q_to: FloatArray) -> Motion:
        """A rest-to-rest quintic from the measured pose to the motion's start, within caps."""
        lim, period = self.supervisor.limits, self.driver.period_s
        delta = np.abs(q_to - q_from)
        duration = float(np.max(np.maximum(1.875 * delta / lim.qd_max,
                                           np.sqrt(5.7735 * delta / lim.qdd_max))))
        duration = max(period, math.ceil(duration * 1.05 / period) * period)
        t = np.arange(1, round(duration / period) + 1) * period
        return Motion(*Quintic(q_from, q_to, duration).at(np.minimum(t, duration)))

    # -- the run ----------------------------------------------------------------------------------
    def run(self, motion: Motion | PlannedMotion, *,
            on_tick: Callable[[int, float], None] | None = None,
            stop_at_s: float | None = None, interaction: Schedule | None = None) -> RunResult:
        """Run ``motion`` from the measured pose; returns when done or stopped and held.
        ``stop_at_s``: a scripted clinician Stop at that driver time (the dry run's
        ``--stop-at-s``), at the same tick in blocks as tick by tick. ``interaction``: an
        :class:`app.interaction.InteractionSchedule`: the motion phase is its windows, the
        reference set-points (rows of ``motion``; in assist held while the patient lags) and
        their interaction commands (the approach and every stop stay position-controlled); the
        supervisor checks every reference set-point at its tick."""
        start_wall = time.perf_counter()
        self.check_motion(motion)
        if self.supervisor.tripped is not None:
            raise MotionRefused(f"the supervisor is stopped ({self.supervisor.tripped.message});"
                                " resume explicitly first")
        state = self.driver.read()
        if state.fault is not None:
            raise MotionRefused(f"driver fault: {state.fault}; resume explicitly first")
        start = self.supervisor.limits.envelope(self.supervisor.joint_names)
        refusal = replace(start, label="the limits (measured start pose)").first_violation(
            None, state.q)
        if refusal is not None:            # outside, or not finite: never a start pose
            raise refusal
        phases: list[Phase] = []
        q_first = first_set_point(motion)
        if np.max(np.abs(state.q - q_first)) > APPROACH_TOLERANCE_RAD:
            approach = self.approach(state.q, q_first)
            self.check_motion(approach)
            phases.append((0, approach))
        phases.append((1, motion))
        self.supervisor.reset()
        recording = Recording(sum(motion_length(m) for _, m in phases) + 2048, self.driver.dof)
        self.running = True
        self._stop_seen_at = None
        self._stop_tick = _ticks_until(stop_at_s, state.t_s, self.driver.period_s)
        self._on_tick, self._outcome = on_tick, None
        self._schedule, self._interacting = interaction, False
        try:
            status, reason, event = self._loop(phases, recording, on_tick)
        finally:
            self.running = self._stopping = False
            latency = None
            if (self._stop.is_set() and self._stop_seen_at is not None
                    and self._stop_requested_at is not None):   # set with the stop event
                latency = self._stop_seen_at - self._stop_requested_at
            self._stop.clear()       # a request made before or during this run applied to it
            self._emergency.clear()
        outcome = self._outcome
        return RunResult(status, reason, event, recording, time.perf_counter() - start_wall,
                         latency, None if outcome is None else outcome.escalation,
                         outcome is not None and outcome.emergency)

    def _loop(self, phases: list[Phase], recording: Recording,
              on_tick: Callable[[int, float], None] | None) -> LoopEnd:
        driver = self.driver
        if (on_tick is None and self.block_ticks > 1 and not driver.realtime
                and isinstance(driver, BlockDriver)):
            return self._loop_blocks(phases, recording)
        # The hot path: every name it calls is bound once, outside the loop.
        publish, every = self.publish, self.publish_every
        read, command, sync = driver.read, driver.command, driver.sync
        check, age, append = self.supervisor.check, self.heartbeat.age_s, recording.append
        stopped, stop_tick = self._stop.is_set, self._stop_tick
        # a run with a schedule is given an interaction driver (no run-time check: a cast)
        interacting = cast(InteractionDriver, driver)
        tick = 0
        for phase, motion in phases:
            schedule = self._schedule if phase == 1 else None
            self._interacting = schedule is not None
            windows: Iterator[Motion | ScheduleWindow] = (
                motion_chunks(motion) if schedule is None else schedule.windows(recording))
            for window in windows:
                for i, (q_cmd, qd_cmd, qdd_cmd) in enumerate(zip(window.q, window.qd,
                                                                 window.qdd)):
                    state = read()
                    if on_tick is not None:
                        on_tick(tick, state.t_s)
                    if tick >= stop_tick:       # as in blocks: the stop's first tick checks it
                        self._scripted_stop(state.t_s)
                        return self._protective_stop(None, *self._last_command(recording),
                                                     recording, tick)
                    event = check(state, q_cmd, qd_cmd, qdd_cmd, age())
                    if event is not None or stopped():
                        return self._protective_stop(event, *self._last_command(recording),
                                                     recording, tick)
                    sent: InteractionCommand | None = None
                    if schedule is None:
                        command(q_cmd, qd_cmd)
                    else:
                        # a schedule's windows (no run-time check: a cast)
                        sent = cast(ScheduleWindow, window).command.row(i)
                        interacting.command_interaction(sent)
                    append(state.t_s, phase, state, q_cmd, qd_cmd)
                    if publish is not None and tick % every == 0:
                        publish(_snapshot(tick, phase, state, q_cmd, qd_cmd, "running",
                                          schedule=schedule, sent=sent))
                    sync()
                    tick += 1
        return "completed", None, None

    def _loop_blocks(self, phases: list[Phase], recording: Recording) -> LoopEnd:
        # _loop checked isinstance(driver, BlockDriver); a run with a schedule is given an
        # interaction block driver (no run-time check: a cast)
        driver, size, tick = cast(InteractionBlockDriver, self.driver), self.block_ticks, 0
        check, ages, stopped = self.supervisor.check_block, self.heartbeat.ages_s, self._stop.is_set
        for phase, motion in phases:
            schedule = self._schedule if phase == 1 else None
            self._interacting = schedule is not None
            windows: Iterator[Motion | ScheduleWindow] = (
                motion_chunks(motion) if schedule is None
                else schedule.windows(recording, ahead_ticks=size))
            for window in windows:
                start, end = 0, len(window.q)
                while start < end:
                    # a block ends before a scripted stop's tick, so the stop starts exactly
                    # there
                    take = min(size, end - start, max(1, self._stop_tick - tick))
                    q_cmd, qd_cmd, qdd_cmd = (a[start:start + take]
                                              for a in (window.q, window.qd, window.qdd))
                    first = start
                    start += take
                    if tick >= self._stop_tick:
                        self._scripted_stop(driver.read().t_s)
                    if stopped():
                        return self._protective_stop(None, *self._last_command(recording),
                                                     recording, tick)
                    sent: InteractionCommand | None = None
                    if schedule is None:
                        states = driver.run_block(q_cmd, qd_cmd)
                    else:
                        scheduled = cast(ScheduleWindow, window)    # a schedule's window
                        sent = scheduled.command.part(first, start)
                        states = driver.run_block_interaction(sent)
                    ran = states.n
                    keep = ran if schedule is None else scheduled.stands(first, states.q,
                                                                         recording.last_q())
                    if keep < ran:          # a decision made ahead was wrong: it ends there
                        states, start = states.head(keep)._replace(fault=None), end
                    n = states.n
                    hit = (check(states, q_cmd[:n], qd_cmd[:n], qdd_cmd[:n], ages(states.t_s))
                           if n else None)
                    done = n if hit is None else hit[0]
                    recording.extend(phase, states.head(done), q_cmd[:done].copy(),
                                     qd_cmd[:done].copy())
                    self._publish_block(tick, phase, states, q_cmd, qd_cmd, done, sent)
                    tick += done
                    if hit is not None:
                        driver.rewind(done)
                        return self._protective_stop(hit[1], *self._last_command(recording),
                                                     recording, tick)
                    if keep < ran:
                        driver.rewind(keep)     # and the next window decides from there
                    elif n < len(q_cmd):        # a driver may end a block early only at a fault
                        driver.disable()
                        raise DriverFault("the driver ended a block early without a fault")
        return "completed", None, None

    def _publish_block(self, tick: int, phase: int, states: JointStates, q_cmd: FloatArray,
                       qd_cmd: FloatArray, done: int, sent: InteractionCommand | None) -> None:
        if self.publish is None:
            return
        schedule = None if sent is None else self._schedule
        for i in range(-tick % self.publish_every, done, self.publish_every):
            self.publish(_snapshot(tick + i, phase, states.row(i), q_cmd[i], qd_cmd[i],
                                   "running", schedule=schedule,
                                   sent=None if sent is None else sent.row(i)))

    def _last_command(self, recording: Recording) -> tuple[FloatArray, FloatArray]:
        """Where a stop brakes from: the last set-point; in an interaction mode the measured
        state (the arm is where the patient took it, not at the reference)."""
        if self._interacting:
            state = self.driver.read()
            return state.q, state.qd
        last = recording.last_command()
        return last if last is not None else (self.driver.read().q, np.zeros(self.driver.dof))

    def _scripted_stop(self, t_s: float) -> None:
        if not self._stop.is_set():
            self.request_stop(f"clinician Stop at t={t_s:.3f} s (scripted)")
        self._stop_tick = 1 << 62

    def _protective_stop(self, event: SafetyEvent | None, q_last: FloatArray,
                         qd_last: FloatArray, recording: Recording, tick: int) -> LoopEnd:
        """The supervised stop (:class:`SupervisedStop`) from the last set-point; the run's
        (status, reason, event)."""
        self._stop_seen_at = time.perf_counter()
        self._stopping = True
        driver = self.driver
        stop = SupervisedStop(self, recording, tick, self._on_tick)
        self._outcome = outcome = stop.run(event, q_last, qd_last)
        reason = event.message if event is not None else self._stop_reason
        status = "aborted" if event is not None else "stopped"
        if outcome.emergency and outcome.escalation is None:
            why = self._emergency_reason or reason
            reason += "" if why == reason else f"; emergency stop: {why}"
            reason += "; power removed (emergency stop)"
        if outcome.escalation is not None:
            status, reason = "aborted", f"{reason}; power removed: {outcome.escalation.message}"
            event = event or outcome.escalation
        tick = stop.tick
        if self.publish is not None:
            state = driver.read()
            last = recording.last_command()
            q_cmd = last[0] if last is not None else state.q
            self.publish(_snapshot(tick, stop.phase, state, q_cmd, np.zeros(driver.dof), status,
                                   reason))
        return status, reason, event

    @staticmethod
    def snapshot(tick: int, phase: int, state: JointState, q_cmd: FloatArray,
                 qd_cmd: FloatArray, status: str, reason: str | None = None) -> Sample:
        """What subscribers get: one sample and the run's status (the stop publishes too)."""
        return _snapshot(tick, phase, state, q_cmd, qd_cmd, status, reason)

    def resume(self) -> None:
        """The explicit resume after a stop: reset a driver fault, then the supervisor latch
        (refused while the arm is outside its limits)."""
        self.driver.reset_fault()
        self.supervisor.resume(self.driver.read())


def _ticks_until(t_s: float | None, now_s: float, period_s: float) -> int:
    """The tick of a run starting at driver time ``now_s`` whose sample is the first at or after
    ``t_s`` (None: never)."""
    if t_s is None:
        return 1 << 62
    return max(0, math.ceil((t_s - now_s) / period_s - 1e-9))


def _snapshot(tick: int, phase: int, state: JointState, q_cmd: FloatArray, qd_cmd: FloatArray,
              status: str, reason: str | None = None, *, schedule: Schedule | None = None,
              sent: InteractionCommand | None = None) -> Sample:
    """What subscribers get: one sample (SI units, arrays copied) and the run's status; with
    the interaction ``schedule`` and the command ``sent`` at that tick, its mode, assistance
    and commanded torque (else position control: passive)."""
    if sent is None:
        return Sample(tick, float(state.t_s), phase, channel_values(state, q_cmd, qd_cmd),
                      status, reason)
    assert schedule is not None, "a command sent comes with its schedule"
    mode = schedule.settings.mode
    values = channel_values(state, q_cmd, qd_cmd, command=sent,
                            assistance=schedule.assistance if mode == "assist" else None)
    return Sample(tick, float(state.t_s), phase, values, status, reason, MODES.index(mode))
