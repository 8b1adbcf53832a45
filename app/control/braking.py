"""The supervised stop, in IEC 60204-1 terms: braking to rest, the emergency stop, the power-off
and the spasm back-off.

A *protective stop* (a supervisor trip, the clinician's Stop) brakes every joint from its last
set-point at the device's stop deceleration (``SafetyLimits.stop_decel``, from the robot's model
file; never the patient's comfort cap) and, once the arm is measured at rest, holds it with power
on (category 2). An *emergency stop* (``Controller.request_stop(emergency=True)``, or any stop
request while a stop is under way) brakes from wherever the set-points are at the emergency
deceleration and then removes power (category 1), or removes power at once where the drive
cannot brake (``emergency_category`` 0). A trip that means the sensors or the drive cannot be
trusted removes power at once.

Every tick of a stop is read, checked by :meth:`Supervisor.check_braking`, sent and recorded
(phase ``stop``): a drive fault, stale or frozen data, a non-finite value, the arm beyond the
range by more than the braking margin, resistance beyond the emergency threshold or a lost
console removes power there and then. The stop is over when every joint's measured speed has
stayed at most ``REST_SPEED`` for ``REST_CONFIRM_S``; an arm not at rest ``SETTLE_MAX_S`` after
its set-points are is a fault too. The braking motion is monotone per joint (it never reverses)
and stays inside the limits (:func:`app.safety.decelerate_to_hold`).

*Back-off* (spasm response, off unless the controller has a :class:`BackOff`): after a stop for
resistance has come to rest, a short rest-to-rest move back the way the arm came (or against the
resistance when it was not moving), inside the range and at a fraction of the velocity cap, as
continuous passive motion devices do; checked before it starts like any motion, supervised like
the braking, recorded as phase ``back_off``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, cast
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.exceptions import InvalidInput
from app.motion.drivers import JointState
from app.safety import SafetyEvent, SafetyLimits, decelerate_to_hold
from app.safety.stop import StopMotion
from app.trajectory.quintic import Quintic

if TYPE_CHECKING:                    # the controller imports this module
    from app.control.controller import Controller
    from app.control.recording import Recording

FloatArray = NDArray[np.float64]

STOP, BACK_OFF = 2, 3                 # phases: indices into app.control.recording.PHASES
REST_SPEED = math.radians(0.5)        # rad/s: a joint this slow is at rest (0.05° in 0.1 s)
REST_CONFIRM_S = 0.05                 # every joint at rest this long ends the stop
SETTLE_MAX_S = 0.25                   # after the set-points are at rest: longer is a fault
MAX_BACK_OFF_DEG = 20.0               # a back-off is a short move


@dataclass(frozen=True)
class BackOff:
    """The spasm response: after a resistance stop, move the joint that moved most back by
    ``distance_deg`` (the others in proportion), at a peak speed of ``speed_fraction`` of the
    velocity cap."""

    distance_deg: float = 5.0
    speed_fraction: float = 0.25

    def __post_init__(self) -> None:
        if not (math.isfinite(self.distance_deg) and 0 < self.distance_deg <= MAX_BACK_OFF_DEG):
            raise InvalidInput("back_off.distance_deg", self.distance_deg,
                               f"a number of degrees > 0 and <= {MAX_BACK_OFF_DEG:g}")
        if not (math.isfinite(self.speed_fraction) and 0 < self.speed_fraction <= 1):
            raise InvalidInput("back_off.speed_fraction", self.speed_fraction,
                               "a fraction of the velocity cap, > 0 and <= 1")


class StopOutcome(NamedTuple):
    """escalation: the fault during the stop that removed power (None: none); emergency: the
    stop became an emergency stop (power removed after braking, or at once)."""

    escalation: SafetyEvent | None
    emergency: bool


class SupervisedStop:
    """One stop of ``controller``'s driver from ``tick`` on, recorded into ``recording``;
    ``on_tick(tick, t_s)`` is called every tick as in the run's loop."""

    def __init__(self, controller: Controller, recording: Recording, tick: int,
                 on_tick: Callable[[int, float], None] | None = None):
        self.controller, self.recording, self.on_tick = controller, recording, on_tick
        self.tick = self.first_tick = tick
        self.driver, self.supervisor = controller.driver, controller.supervisor
        self.limits = controller.supervisor.limits
        period = self.driver.period_s
        self.rest_ticks = max(1, math.ceil(REST_CONFIRM_S / period - 1e-9))
        self.settle_ticks = max(1, math.ceil(SETTLE_MAX_S / period - 1e-9))
        self.escalation: SafetyEvent | None = None
        self.emergency = controller.emergency_requested()
        self.phase = STOP                 # the phase of the last tick recorded (a back-off's)

    def run(self, cause: SafetyEvent | None, q_last: FloatArray, qd_last: FloatArray
            ) -> StopOutcome:
        """Stop from the last set-point (``q_last``, ``qd_last``); ``cause``: the supervisor's
        event, None for a request."""
        self.supervisor.start_braking(cause)
        if cause is not None and cause.power_off:        # sensors or drive cannot be trusted
            self._power_off(None)
        elif self.emergency and self.limits.emergency_category == 0:
            self._power_off(None)
        elif self._brake(q_last, qd_last, STOP):
            if self.emergency:                           # category 1: braked, now power off
                self._power_off(None)
            else:
                self.driver.hold()
                if (cause is not None and cause.kind == "interaction_torque"
                        and self.controller.back_off is not None):
                    self._back_off(cause, qd_last, self.controller.back_off)
        return StopOutcome(self.escalation, self.emergency)

    # -- braking to rest ----------------------------------------------------------------------
    def _plan(self, q0: FloatArray, qd0: FloatArray) -> StopMotion:
        lim = self.limits
        # SafetyLimits.__post_init__ makes both (dof,) arrays (the fields also take None or a
        # number): casts for the type checker, nothing checked at run time
        emergency_decel = cast(FloatArray, lim.emergency_decel)
        decel = emergency_decel if self.emergency else cast(FloatArray, lim.stop_decel)
        return decelerate_to_hold(q0, qd0, q_lo=lim.q_lo, q_hi=lim.q_hi, decel=decel,
                                  emergency_decel=emergency_decel,
                                  period_s=self.driver.period_s)

    def _brake(self, q0: FloatArray, qd0: FloatArray, phase: int) -> bool:
        """Brake to a measured rest; False when power had to be removed."""
        plan, i, still = self._plan(q0, qd0), 0, 0
        hold = _Hold(plan, qd0, self.limits)
        while True:
            state = self._read()
            if not self.emergency and self.controller.emergency_requested():
                self.emergency = True                    # escalate from the current set-point
                if self.limits.emergency_category == 0:
                    self._power_off(None)
                    return False
                last = self.recording.last_command()
                q_from, qd_from = last if last is not None else (q0, qd0)
                plan, i = self._plan(q_from, qd_from), 0
                hold = _Hold(plan, qd_from, self.limits)
            braked = i >= len(plan.q) - 1
            if braked:
                q_cmd, qd_cmd = hold.update(state), plan.qd[-1]      # qd 0
            else:
                q_cmd, qd_cmd = plan.q[i], plan.qd[i]
            if not self._supervised(state, q_cmd, qd_cmd):
                return False
            still = still + 1 if bool(np.all(np.abs(state.qd) <= REST_SPEED)) else 0
            # an emergency stop removes power at standstill; a protective stop confirms it
            if braked and still >= (1 if self.emergency else self.rest_ticks):
                if not self.emergency:          # else the power-off records this sample
                    self._record(state, q_cmd, qd_cmd, phase)
                return True
            if i >= len(plan.q) - 1 + self.settle_ticks:
                self._escalate(SafetyEvent(
                    float(state.t_s), "not_at_rest", "while braking: the arm is not at rest "
                    f"{SETTLE_MAX_S * 1e3:.0f} ms after its set-points are (fastest joint "
                    f"{math.degrees(float(np.max(np.abs(state.qd)))):.2f}°/s, at rest below "
                    f"{math.degrees(REST_SPEED):.2f}°/s)"))
                return False
            self._send(state, q_cmd, qd_cmd, phase)
            i += 1

    # -- the spasm back-off -------------------------------------------------------------------
    def _back_off(self, cause: SafetyEvent, qd_last: FloatArray, back_off: BackOff) -> None:
        from app.control.controller import Motion
        from app.exceptions import MotionRefused

        last = self.recording.last_command()
        q_rest = np.array(last[0] if last is not None else self.driver.read().q, float)
        direction = -np.asarray(qd_last, float)
        if not np.max(np.abs(direction)) > 1e-6 and cause.joint is not None:
            j = self.supervisor.joint_names.index(cause.joint)    # resisted while holding
            direction = np.zeros(self.driver.dof)
            direction[j] = -math.copysign(1.0, cause.value or 0.0)
        motion = back_off_motion(q_rest, direction, back_off, self.limits,
                                 self.driver.period_s)
        if motion is None:
            return
        try:
            self.controller.check_motion(Motion(*motion))
        except MotionRefused:               # fail closed: a back-off that does not fit stays put
            return
        self.supervisor.start_braking(cause)
        for q_cmd, qd_cmd in zip(motion[0], motion[1]):
            state = self._read()
            if self.controller.emergency_requested():
                self.emergency = True
                last = self.recording.last_command()
                assert last is not None, "a back-off follows a recorded stop"
                if self.limits.emergency_category == 0 or self._brake(*last, STOP):
                    self._power_off(None)
                return
            if not self._supervised(state, q_cmd, qd_cmd):
                return
            self._send(state, q_cmd, qd_cmd, BACK_OFF)
        self.driver.hold()

    # -- one tick -----------------------------------------------------------------------------
    def _read(self) -> JointState:
        state = self.driver.read()
        if self.on_tick is not None and self.tick > self.first_tick:
            self.on_tick(self.tick, state.t_s)     # the stop's first tick is the run's last
        return state

    def _supervised(self, state: JointState, q_cmd: FloatArray, qd_cmd: FloatArray) -> bool:
        event = self.supervisor.check_braking(state, q_cmd, qd_cmd,
                                              self.controller.heartbeat.age_s())
        if event is None:
            return True
        self._escalate(event)
        return False

    def _send(self, state: JointState, q_cmd: FloatArray, qd_cmd: FloatArray,
              phase: int) -> None:
        driver, controller = self.driver, self.controller
        driver.command(q_cmd, qd_cmd)
        self._record(state, q_cmd, qd_cmd, phase)
        if controller.publish is not None and self.tick % controller.publish_every == 0:
            controller.publish(controller.snapshot(self.tick, phase, state, q_cmd, qd_cmd,
                                                   "stopping"))
        driver.sync()
        self.tick += 1

    def _record(self, state: JointState, q_cmd: FloatArray, qd_cmd: FloatArray,
                phase: int) -> None:
        self.phase = phase
        self.recording.append(state.t_s, phase, state, np.array(q_cmd, float),
                              np.array(qd_cmd, float))

    def _escalate(self, event: SafetyEvent) -> None:
        self.escalation = event
        self._power_off(event)

    def _power_off(self, event: SafetyEvent | None) -> None:
        """Remove power now; the sample then is recorded (set-point: where the arm is)."""
        self.driver.disable()
        state = self.driver.read()
        self.recording.append(state.t_s, STOP, state, state.q, np.zeros(self.driver.dof))
        self.phase = STOP
        self.recording.power_off_t_s = float(state.t_s)


class _Hold:
    """Where each joint holds once its braking set-points are at rest: where it is measured to
    stop. A servo lags while it brakes, so the arm runs a little past the set-point's rest and
    would be pulled back (a reversal, and a ringing that delays the rest by 100 ms on the twin);
    instead, each joint's hold moves on to the measured angle at the first tick its measured
    speed crosses zero or falls to REST_SPEED, never back against the braking direction and
    never outside the limits. Joints that were not braking hold where they are measured then."""

    def __init__(self, plan: StopMotion, qd0: FloatArray, limits: SafetyLimits):
        self.q = np.array(plan.q[-1], float)
        self.direction = np.sign(np.asarray(qd0, float))
        self.limits = limits
        self.placed = np.zeros(len(self.q), bool)
        self.qd_before: FloatArray | None = None

    def update(self, state: JointState) -> FloatArray:
        qd = state.qd
        before = qd if self.qd_before is None else self.qd_before
        stopping = (np.sign(qd) != np.sign(before)) | (np.abs(qd) <= REST_SPEED)
        forward = (state.q - self.q) * self.direction >= 0      # braking joints: never back
        place = stopping & forward & ~self.placed
        if place.any():
            lim = self.limits
            self.q[place] = np.clip(state.q[place], lim.q_lo[place], lim.q_hi[place])
        self.placed |= stopping
        self.qd_before = qd.copy()
        return self.q.copy()


def back_off_motion(q_rest: FloatArray, direction: ArrayLike, back_off: BackOff,
                    limits: SafetyLimits, period_s: float
                    ) -> tuple[FloatArray, FloatArray, FloatArray] | None:
    """(q, qd, qdd) at the control period of a rest-to-rest quintic from ``q_rest`` along
    ``direction`` (the largest component moves ``back_off.distance_deg``), clipped to the range,
    its peak speed ``speed_fraction`` of the cap and its acceleration within the cap; None when
    there is no room to move."""
    towards = np.asarray(direction, float)
    scale = float(np.max(np.abs(towards)))
    if not scale > 0:
        return None
    target = np.clip(q_rest + towards / scale * math.radians(back_off.distance_deg),
                     limits.q_lo, limits.q_hi)
    delta = np.abs(target - q_rest)
    if not float(delta.max()) > math.radians(0.1):
        return None
    duration = float(np.max(np.maximum(
        1.875 * delta / (back_off.speed_fraction * limits.qd_max),
        np.sqrt(5.7735 * delta / limits.qdd_max))))
    duration = math.ceil(duration * 1.05 / period_s) * period_s
    t = np.arange(1, round(duration / period_s) + 1) * period_s
    return Quintic(q_rest, target, duration).at(np.minimum(t, duration))
