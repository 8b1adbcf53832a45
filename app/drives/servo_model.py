"""The motor behind a simulated drive: CSP interpolation, a position loop and a rigid load.

Counts and seconds throughout. In *operation enabled* the drive interpolates linearly from the
previous target to the one latched at SYNC over the interpolation period, and a PD loop with
velocity feed-forward (natural frequency ``bandwidth_hz``, damping ``damping``) drives the load
``J q'' + b q' = tau``, torque saturated at the drive's max torque, integrated at ``substep_s``.
In *quick stop active* (and *fault reaction active*) it brakes at the quick-stop deceleration to
rest. With the power stage off the joint's brake holds it where it is; a joint without a brake
falls under its load (``fall``). A jammed joint (``jammed``) does not move whatever the torque:
its following error grows.
"""

from __future__ import annotations

import math


class ServoAxis:
    """One axis. ``accel_per_torque``: counts/s² per per-mille of torque (from the inertia);
    ``friction_per_velocity``: per mille of torque per count/s of velocity."""

    def __init__(self, *, position: float, accel_per_torque: float, friction_per_velocity: float,
                 bandwidth_hz: float = 60.0, damping: float = 1.0, substep_s: float = 2.5e-4):
        self.position, self.velocity, self.torque = float(position), 0.0, 0.0
        self.start = self.end = float(position)
        self._accel_per_torque = accel_per_torque
        self._friction = friction_per_velocity
        omega = 2.0 * math.pi * bandwidth_hz
        self._kp, self._kd = omega * omega, 2.0 * damping * omega
        self._substep = substep_s
        self.jammed = False

    def hold_here(self) -> None:
        """Take the present position as the interpolator's start and end (on enabling)."""
        self.start = self.end = self.position

    def latch(self, target: float) -> None:
        """A new target at SYNC: the next segment runs from the last target to this one."""
        self.start, self.end = self.end, float(target)

    def follow(self, period_s: float, max_torque: float, offset: float = 0.0) -> None:
        """One interpolation period in operation enabled (CSP); ``offset``: the torque
        feed-forward [per mille] added to the loop's (0x60B2)."""
        steps = max(1, round(period_s / self._substep))
        dt = period_s / steps
        slope = (self.end - self.start) / period_s
        if self.jammed:
            self.velocity, self.torque = 0.0, math.copysign(max_torque, slope or 1.0)
            return
        x, v, tau = self.position, self.velocity, 0.0
        kp, kd, per_torque, friction = self._kp, self._kd, self._accel_per_torque, self._friction
        for i in range(1, steps + 1):
            reference = self.start + slope * (i - 1) * dt     # at the start of the step
            accel = kp * (reference - x) + kd * (slope - v)
            tau = min(max(accel / per_torque + friction * v + offset, -max_torque), max_torque)
            v += (tau - friction * v) * per_torque * dt
            x += v * dt
        self.position, self.velocity, self.torque = x, v, tau

    def brake(self, period_s: float, deceleration: float) -> bool:
        """One period of a quick stop at ``deceleration`` [counts/s²]; True once at rest."""
        dv = deceleration * period_s
        if abs(self.velocity) <= dv:
            t_stop = abs(self.velocity) / deceleration if deceleration > 0 else 0.0
            self.position += 0.5 * self.velocity * t_stop
            self.velocity = 0.0
        else:
            v0 = self.velocity
            self.velocity = v0 - math.copysign(dv, v0)
            self.position += 0.5 * (v0 + self.velocity) * period_s
        self.torque = -math.copysign(deceleration / self._accel_per_torque, self.velocity) \
            if self.velocity else 0.0
        self.start = self.end = self.position
        return self.velocity == 0.0

    def power_off(self) -> None:
        """The power stage is off: the brake holds the joint."""
        self.velocity, self.torque = 0.0, 0.0
        self.start = self.end = self.position

    def drive_torque(self, period_s: float, torque: float, max_torque: float) -> None:
        """One period of cyclic synchronous torque: ``torque`` [per mille] on the load."""
        tau = min(max(torque, -max_torque), max_torque)
        if self.jammed:
            self.velocity, self.torque = 0.0, tau
            return
        steps = max(1, round(period_s / self._substep))
        dt = period_s / steps
        x, v = self.position, self.velocity
        for _ in range(steps):
            v += (tau - self._friction * v) * self._accel_per_torque * dt
            x += v * dt
        self.position, self.velocity, self.torque = x, v, tau
        self.start = self.end = x              # back to CSP: from where it stands

    def fall(self, period_s: float, gravity_accel: float) -> None:
        """One period unpowered and unbraked: the load's weight accelerates the joint at
        ``gravity_accel`` [counts/s²] against the friction."""
        if self.jammed:
            self.power_off()
            return
        steps = max(1, round(period_s / self._substep))
        dt = period_s / steps
        damping = self._friction * self._accel_per_torque       # counts/s² per count/s
        x, v = self.position, self.velocity
        for _ in range(steps):
            v += (gravity_accel - damping * v) * dt
            x += v * dt
        self.position, self.velocity, self.torque = x, v, 0.0
        self.start = self.end = x

    @property
    def following_error(self) -> float:
        """The interpolator's present target minus the position [counts]."""
        return self.end - self.position
