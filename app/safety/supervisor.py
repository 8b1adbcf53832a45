"""The supervisor: checks measured and commanded state every control tick and latches a stop.

Independent of the planner: it knows only the limits, the state the driver measures, the
set-points the controller sends and the console's heartbeat. It cannot be turned off; once it
trips it stays tripped until ``resume`` is called explicitly and the arm is back inside.
Non-finite values trip it (every check is written so that NaN fails it).

It checks a block of consecutive samples at once (:meth:`Supervisor.check_block`), vectorised:
one sample a tick on a real robot (:meth:`Supervisor.check`), a block of ticks on a fast twin.
Either way each sample is judged exactly as if it came alone, in order, and the first one that
trips is named.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from collections.abc import Callable, Sequence

import numpy as np

from app.motion.drivers import JointState, JointStates
from app.envelope.checker import first_row_outside, one_layout as _one_layout
from app.exceptions import ConsoleError, LimitViolation
from app.safety.acceleration import MeasuredAcceleration
from app.safety.arm_weight import HeldArmWeight
from app.safety.braking_check import BrakingCheck
from app.safety.limits import SafetyLimits

# Besides the envelope (app.envelope: angles, humerus twist, caps, NaN; measured and commanded),
# the per-tick check packs these quantities, dof values each, into one vector.
_CHANNELS = ("tracking", "interaction_torque", "acceleration")
_POWER_OFF = {"driver_fault", "stale_data", "frozen_encoder", "non_finite"}
_ENVELOPE_KINDS = {"angle": "rom", "twist": "humerus_twist", "velocity": "velocity",
                   "acceleration": "acceleration", "finite": "non_finite"}
_ACCEL_FILTER_S = 0.02        # low-pass time constant of the measured acceleration [s]
_NO_TWIST = np.empty(0)


@dataclass(frozen=True)
class SafetyEvent:
    """Why the supervisor stopped motion. value / limit in SI units (rad, rad/s, N·m, s)."""

    t_s: float
    kind: str
    message: str
    joint: str | None = None
    value: float | None = None
    limit: float | None = None

    @property
    def power_off(self) -> bool:
        """True: hold and remove power (the sensors or the drive cannot be trusted);
        False: decelerate to a hold within the limits."""
        return self.kind in _POWER_OFF


class ResumeRefused(ConsoleError):
    """Motion cannot resume: the arm is not back inside its limits (or its pose is not finite),
    or the driver is faulted. ``field`` (a joint id, or ``driver``), ``value`` (the measured
    angle [deg], or the fault) and ``allowed`` reach the 409 body."""

    def __init__(self, message: str, *, field: str | None, value: object,
                 allowed: str | None):
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(message)


def check_resume(state: JointState, limits: SafetyLimits, joint_names: Sequence[str]) -> None:
    """The resume rules: no driver fault, the measured pose finite and inside the limits with
    the supervisor's margin, angles and humerus twist (the measured envelope, the same check the
    supervisor makes every tick); else :class:`ResumeRefused` naming the joint or the twist."""
    if state.fault is not None:
        raise ResumeRefused(f"driver is faulted: {state.fault}; reset the driver first",
                            field="driver", value=str(state.fault), allowed="no drive fault")
    envelope = replace(limits.envelope(tuple(joint_names), measured=True),
                       label="the limits with the supervisor's margin")
    violation = envelope.first_violation(None, state.q)
    if violation is None:
        return
    if violation.quantity == "finite":
        raise ResumeRefused(f"{violation.field} measures {violation.value}: the arm's pose is "
                            "unknown; check the encoders", field=violation.field,
                            value=violation.value, allowed="a finite angle")
    what = violation.field if violation.quantity == "angle" else "the humerus twist"
    raise ResumeRefused(f"{what} is at {violation.value:.2f}°, outside "
                        f"{violation.lo:.2f}°..{violation.hi:.2f}° ({envelope.label}); move it "
                        "back by hand first", field=violation.field,
                        value=round(float(violation.value), 3), allowed=violation.allowed)


class Supervisor:
    """Safety checks over ``limits`` for joints ``joint_names``, sampled every ``period_s``.

    ``arm_weight``: q (n, dof) -> the torque the patient's arm weighs on each joint there
    (``app.twin.arm.ArmWeight``, the patient's anthropometric segments). Given, the interaction
    limit applies to the resistance, the interaction torque minus that weight (evaluated every
    4 ms of driver time, :mod:`app.safety.arm_weight`), so it means the same for a light and a
    heavy arm; without it, to the interaction torque itself.
    """

    def __init__(self, limits: SafetyLimits, joint_names: tuple[str, ...], period_s: float, *,
                 arm_weight: Callable[[np.ndarray], np.ndarray] | None = None):
        if len(joint_names) != limits.dof:
            raise ValueError("one joint name per limit")
        self.limits, self.joint_names, self.period_s = limits, tuple(joint_names), period_s
        self._weight = None if arm_weight is None else HeldArmWeight(arm_weight, limits.dof)
        n = limits.dof
        self._commanded = limits.envelope(self.joint_names)
        self._measured = limits.envelope(self.joint_names, measured=True)
        self._hi = np.concatenate([np.full(n, limits.tracking_max), limits.interaction_max,
                                   limits.measured_accel_max])
        self._lo = -self._hi
        self._n = n
        self._stale_ticks = max(1, math.ceil(limits.stale_after_s / period_s))
        self._frozen_ticks = max(2, math.ceil(limits.frozen_after_s / period_s))
        self._acceleration = MeasuredAcceleration(n, _ACCEL_FILTER_S)
        self._event: SafetyEvent | None = None
        self.mode, self._weight_share = "passive", 1.0
        self._braking = BrakingCheck(limits, period_s, self._stale_ticks, self._frozen_ticks)
        self.reset()

    def reset(self) -> None:
        """Forget history (a new run); a latched event is kept."""
        self._last_seq, self._same_seq = np.nan, 0
        self._last_q: np.ndarray | None = None
        self._same_q = 0
        self._acceleration.reset()
        if self._weight is not None:
            self._weight.reset()

    def set_mode(self, mode: str, *, power_max_w: float | None = None,
                 weight_share: float = 1.0) -> None:
        """The interaction mode of the coming run. In ``passive`` the first packed check is the
        tracking error; in an interaction mode (transparent, assist, resist), where the arm
        may legitimately leave the reference, it is replaced by a bound on the interaction
        power |tau_interaction · qd| <= ``power_max_w`` per joint [W], and the resistance is
        the interaction torque outside the band from 0 to ``weight_share`` x the arm's weight
        (what the robot may carry in that mode). Every other check stays."""
        if mode == "passive":
            self._hi[:self._n], self._weight_share = self.limits.tracking_max, 1.0
        else:
            if power_max_w is None or not power_max_w > 0:
                raise ValueError("an interaction mode needs a positive power bound")
            self._hi[:self._n], self._weight_share = power_max_w, float(weight_share)
        self._lo = -self._hi
        self.mode = mode

    @property
    def tripped(self) -> SafetyEvent | None:
        return self._event

    def check(self, state: JointState, q_cmd: np.ndarray, qd_cmd: np.ndarray,
              qdd_cmd: np.ndarray, heartbeat_age_s: float) -> SafetyEvent | None:
        """Check one tick: the measured ``state`` and the set-points about to be sent (each
        (dof,)); returns the (latched) event, or None when all is well."""
        hit = self.check_block(JointStates.of(state), np.reshape(q_cmd, (1, -1)),
                               np.reshape(qd_cmd, (1, -1)), np.reshape(qdd_cmd, (1, -1)),
                               np.array((heartbeat_age_s,), dtype=float))
        return None if hit is None else hit[1]

    def check_block(self, states: JointStates, q_cmd: np.ndarray, qd_cmd: np.ndarray,
                    qdd_cmd: np.ndarray, heartbeat_age_s: np.ndarray
                    ) -> tuple[int, SafetyEvent] | None:
        """Check ``states.n`` consecutive ticks: the samples, the set-points sent after each
        ((n, dof)) and the console heartbeat's age at each ((n,) [s]). Returns the first tick
        that trips and its event (tick 0 and the latched event when already stopped), or
        None when all is well."""
        if self._event is not None:
            return 0, self._event
        hit = self._first_trip(states, q_cmd, qd_cmd, qdd_cmd, heartbeat_age_s)
        if hit is not None:
            self._event = hit[1]
        return hit

    def _first_trip(self, states: JointStates, q_cmd: np.ndarray, qd_cmd: np.ndarray,
                    qdd_cmd: np.ndarray, heartbeat_age_s: np.ndarray
                    ) -> tuple[int, SafetyEvent] | None:
        n, t, seq, q = states.n, states.t_s, states.seq, states.q
        # Stale data: the sample counter repeats for stale_ticks ticks.
        same_seq = seq == np.concatenate(((self._last_seq,), seq[:-1]))
        self._same_seq, stale, seq_runs = _runs(same_seq, self._same_seq, self._stale_ticks)
        self._last_seq = seq[-1]
        # Frozen encoder: every angle repeats bit for bit while the set-points move.
        bits = np.ascontiguousarray(q, dtype=np.float64).view(np.int64)
        before = ~bits[0] if self._last_q is None else self._last_q
        same_q = (bits == np.concatenate((before[None], bits[:-1]))).all(axis=1)
        if same_q.any():
            same_q &= np.abs(qd_cmd).max(axis=1) > 1e-3
        self._same_q, frozen, q_runs = _runs(same_q, self._same_q, self._frozen_ticks)
        self._last_q = bits[-1].copy()
        # The limits on every channel, the measured acceleration among them.
        resistance = states.tau_interaction
        passive = self.mode == "passive"
        if self._weight is not None:
            weight = self._weight.update(t, q)
            if passive:
                resistance = resistance - weight
            else:                   # outside the band the robot may carry in this mode
                carried = self._weight_share * weight
                resistance = resistance - np.clip(resistance, np.minimum(carried, 0.0),
                                                  np.maximum(carried, 0.0))
        first = q_cmd - q if passive else states.tau_interaction * states.qd
        # the packed comparison of the envelope (one compiled search, no packed copy)
        channels = _one_layout([first, resistance, self._acceleration.update(t, states.qd)])
        packed = first_row_outside(self._lo, self._hi, channels[0], _NO_TWIST, channels[1],
                                   self._n, channels[2], self._n)
        beating = heartbeat_age_s <= self.limits.heartbeat_timeout_s
        measured = self._measured.first_outside(t, q, states.qd)
        commanded = self._commanded.first_outside(t, q_cmd, qd_cmd, qdd_cmd)
        firsts = (n - 1 if states.fault is not None else n, stale, frozen,
                  n if beating.all() else _first(~beating, n),
                  n if measured is None else measured[0])
        k = min(min(firsts), packed, n if commanded is None else commanded[0])
        if k == n:
            return None
        tk = float(t[k])
        if k == packed:                 # the channels' values and verdicts at the trip
            x = np.concatenate([c[k] for c in channels])
            inside = (x >= self._lo) & (x <= self._hi)
        if k == firsts[0]:
            return k, SafetyEvent(tk, "driver_fault", f"driver fault: {states.fault}")
        if seq_runs is not None and k == firsts[1]:       # no runs: firsts[1] is n
            return k, SafetyEvent(tk, "stale_data", f"no new measurement for {seq_runs[k]} "
                                  f"control periods (sample {seq[k]})")
        if q_runs is not None and k == firsts[2]:
            return k, SafetyEvent(tk, "frozen_encoder", f"encoders repeat the same angles for "
                                  f"{q_runs[k] * self.period_s * 1e3:.0f} ms while commanded "
                                  "to move")
        if k == firsts[3]:
            age, timeout = float(heartbeat_age_s[k]), self.limits.heartbeat_timeout_s
            return k, SafetyEvent(tk, "heartbeat", f"console heartbeat missed for "
                                  f"{age * 1e3:.0f} ms (timeout {timeout * 1e3:.0f} ms)",
                                  value=age, limit=timeout)
        if measured is not None and k == measured[0]:           # firsts[4]
            return k, _envelope_event("measured", measured[1])
        if commanded is not None and k == commanded[0] and commanded[1].quantity == "finite":
            return k, _envelope_event("commanded", commanded[1])
        if k == packed and not inside[:2 * self._n].all():
            return k, self._describe(tk, x, int(np.argmin(inside)))
        if commanded is not None and k == commanded[0]:
            return k, _envelope_event("commanded", commanded[1])
        return k, self._describe(tk, x, int(np.argmin(inside)))

    def _describe(self, t: float, x: np.ndarray, index: int) -> SafetyEvent:
        channel, j = _CHANNELS[index // self._n], index % self._n
        joint, value = self.joint_names[j], float(x[index])
        lo, hi = float(self._lo[index]), float(self._hi[index])
        if channel == "tracking" and self.mode != "passive":
            channel = "interaction_power"
        kind = channel
        if channel == "interaction_power":
            reading = f"{value:.2f} W; allowed {lo:.2f}..{hi:.2f} W ({self.mode} mode)"
        elif channel == "interaction_torque":
            reading = f"{value:.3f} N·m; allowed {lo:.2f}..{hi:.2f} N·m"
            if self._weight is not None:
                channel = "resistance"
                what = ("interaction torque minus the arm's weight" if self.mode == "passive"
                        else f"interaction torque beyond what {self.mode} mode may carry")
                reading = reading.replace(" N·m;", f" N·m ({what});", 1)
        else:
            unit = "°/s²" if kind == "acceleration" else "°"
            reading = (f"{math.degrees(value):.2f}{unit}; allowed {math.degrees(lo):.2f}.."
                       f"{math.degrees(hi):.2f}{unit}")
        name = channel.replace("_", " ")
        return SafetyEvent(t, kind, f"{joint} {name} {reading} at t={t:.3f} s", joint=joint,
                           value=value, limit=hi if value > hi else lo)

    # -- while a stop brakes ----------------------------------------------------------------------
    def start_braking(self, cause: SafetyEvent | None) -> None:
        """A stop begins (``cause``: the event that started it, None for a request): the braking
        check starts its own history, the same in blocks and tick by tick."""
        self._braking.start(None if cause is None else cause.kind)
        if self._weight is not None:
            self._weight.reset()

    def check_braking(self, state: JointState, q_cmd: np.ndarray, qd_cmd: np.ndarray,
                      heartbeat_age_s: float) -> SafetyEvent | None:
        """Check one tick of a stop: the faults that make braking itself unsafe (driver fault,
        stale or frozen data, non-finite values, the measured angle beyond the range by more
        than ``braking_margin``, resistance beyond ``interaction_emergency``, a lost console
        unless that started the stop). Returns the event (power must be removed) or None. It
        does not latch: the stop that calls it ends the run."""
        weight = None if self._weight is None else self._weight.update(
            np.array((state.t_s,)), state.q[None])[0]
        trip = self._braking.check(state, qd_cmd, heartbeat_age_s, weight, self.joint_names)
        return None if trip is None else SafetyEvent(float(state.t_s), *trip)

    def resume(self, state: JointState) -> None:
        """Clear the latched event: explicit only, and only with the arm inside its limits."""
        check_resume(state, self.limits, self.joint_names)
        self._event = None
        self.reset()


def _envelope_event(which: str, violation: LimitViolation) -> SafetyEvent:
    """A supervisor event from the envelope's violation (values in SI units)."""
    if violation.si is None or violation.t_s is None:  # the supervisor's checks give both
        raise ValueError(f"an envelope violation without its time or SI values: {violation}")
    value, lo, hi = violation.si
    limit = None if violation.quantity == "finite" else (hi if value > hi else lo)
    joint = None if violation.field == "humerus_twist" else violation.field
    return SafetyEvent(violation.t_s, _ENVELOPE_KINDS[violation.quantity],
                       f"{which} {violation}", joint=joint, value=value, limit=limit)


def _runs(condition: np.ndarray, carried: int, limit: int
          ) -> tuple[int, int, np.ndarray | None]:
    """Runs of consecutive samples meeting ``condition`` (``carried``: the run at the end of
    the previous block): (the run at the last sample, the first sample whose run reaches
    ``limit`` or len(condition), the run at each sample or None when no sample meets it)."""
    n = len(condition)
    if not condition.any():
        return 0, n, None
    index = np.arange(n)
    last_unmet = np.maximum.accumulate(np.where(condition, -1, index))
    runs = np.where(last_unmet >= 0, index - last_unmet, index + 1 + carried)
    return int(runs[-1]), _first(runs >= limit, n), runs


def _first(mask: np.ndarray, none: int) -> int:
    """The index of the first True in ``mask``, or ``none``."""
    k = int(mask.argmax())
    return k if mask[k] else none

