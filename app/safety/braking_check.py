"""The supervisor's check while a stop brakes: the faults that make braking itself unsafe.

The supervisor latches its first event, so once a stop is under way its ordinary check has
nothing more to say; this one keeps watching the stop (:meth:`Supervisor.check_braking`). A trip
here means power must be removed at once: the drive faulted, the data went stale or froze, a value
is not finite, the measured angle left the range by more than ``braking_margin`` (the braking is
not holding the arm), the resistance passed the emergency threshold (a spasm growing against the
brake), or the console was lost (unless that is what started the stop). It has its own history,
started at the stop's first tick, so a stop is judged the same in blocks and tick by tick. Every
comparison is written so that NaN fails it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from app.motion.drivers import JointState
from app.safety.limits import SafetyLimits

PREFIX = "while braking: "
# A trip: (kind, message, joint, value, limit), the fields of a SafetyEvent after its time.
Trip = tuple[str, str, str | None, float | None, float | None]


class BrakingCheck:
    """One tick a call. ``check`` returns None, or the trip as (kind, message, joint, value,
    limit), the fields of a :class:`SafetyEvent` after its time."""

    def __init__(self, limits: SafetyLimits, period_s: float, stale_ticks: int,
                 frozen_ticks: int):
        n = limits.dof
        self.limits, self.period_s = limits, period_s
        self.stale_ticks, self.frozen_ticks = stale_ticks, frozen_ticks
        # Channels: measured angle, measured velocity (must be finite), resistance.
        emergency = limits.interaction_emergency
        if emergency is None or limits.braking_margin is None:    # SafetyLimits fills both
            raise ValueError("SafetyLimits without interaction_emergency or braking_margin")
        self.lo: np.ndarray = np.concatenate((limits.q_lo - limits.braking_margin,
                                              np.full(n, -np.inf), -emergency))
        self.hi: np.ndarray = np.concatenate((limits.q_hi + limits.braking_margin,
                                              np.full(n, np.inf), emergency))
        self.n = n
        self.start(None)

    def start(self, cause_kind: str | None) -> None:
        """A new stop, started by an event of ``cause_kind`` (None: a stop request)."""
        self.cause = cause_kind
        self.last_seq, self.same_seq = np.nan, 0
        self.last_q: np.ndarray | None = None
        self.same_q = 0

    def check(self, state: JointState, qd_cmd: np.ndarray, heartbeat_age_s: float,
              weight: np.ndarray | None, joint_names: Sequence[str]) -> Trip | None:
        """``state`` measured this tick, ``qd_cmd`` the set-point about to be sent, the
        console's heartbeat age [s], the arm's weight at each joint [N·m] (None: none)."""
        t = float(state.t_s)
        if state.fault is not None:
            return "driver_fault", f"{PREFIX}driver fault: {state.fault}", None, None, None
        self.same_seq = self.same_seq + 1 if state.seq == self.last_seq else 0
        self.last_seq = state.seq
        if self.same_seq >= self.stale_ticks:
            return ("stale_data", f"{PREFIX}no new measurement for {self.same_seq} control "
                    f"periods (sample {state.seq})", None, None, None)
        bits = np.ascontiguousarray(state.q, dtype=np.float64).view(np.int64)
        moving = np.abs(qd_cmd).max() > 1e-3
        same = self.last_q is not None and bool((bits == self.last_q).all())
        self.same_q = self.same_q + 1 if same and moving else 0
        self.last_q = bits.copy()
        if self.same_q >= self.frozen_ticks:
            return ("frozen_encoder", f"{PREFIX}encoders repeat the same angles for "
                    f"{self.same_q * self.period_s * 1e3:.0f} ms while commanded to move",
                    None, None, None)
        timeout = self.limits.heartbeat_timeout_s
        if self.cause != "heartbeat" and not heartbeat_age_s <= timeout:
            return ("heartbeat", f"{PREFIX}console heartbeat missed for "
                    f"{heartbeat_age_s * 1e3:.0f} ms (timeout {timeout * 1e3:.0f} ms)", None,
                    float(heartbeat_age_s), timeout)
        resistance = state.tau_interaction if weight is None else state.tau_interaction - weight
        x = np.concatenate((state.q, state.qd, resistance))
        inside = (x >= self.lo) & (x <= self.hi)
        if inside.all():
            return None
        index = int(np.argmin(inside))
        channel, j = ("angle", "velocity", "resistance")[index // self.n], index % self.n
        value, lo, hi = float(x[index]), float(self.lo[index]), float(self.hi[index])
        if not math.isfinite(value):
            kind, reading = "non_finite", f"{value}; must be finite"
        elif channel == "resistance":
            kind, reading = "interaction_torque", (f"{value:.3f} N·m (interaction torque minus "
                                                   f"the arm's weight); the emergency threshold "
                                                   f"is ±{hi:.2f} N·m")
        else:
            kind, reading = "rom", (f"{math.degrees(value):.2f}°; allowed while braking "
                                    f"{math.degrees(lo):.2f}..{math.degrees(hi):.2f}°")
        joint = joint_names[j]
        return (kind, f"{PREFIX}{joint} measured {channel} {reading} at t={t:.3f} s", joint,
                value, hi if value > hi else lo)
