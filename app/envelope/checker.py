"""The one limit checker: what a motion may reach, and the first sample that leaves it.

Planning validation (every 1 kHz sample and segment boundary), the controller's pre-motion check
(every set-point, the approach move included) and the supervisor (every tick: the set-points
against the envelope, the measurements against the same envelope widened by the margins) all
call :meth:`MotionEnvelope.first_violation`, so they share the limits, the tolerances, the order
of the checks and the error (:class:`app.exceptions.LimitViolation`, whose ``field``, ``value``,
``allowed`` and ``t_s`` reach every refusal body).

The checks, per sample: every value finite, every joint angle inside its range, the humerus twist
(:mod:`app.kinematics.twist`) inside its range, every |velocity| and |acceleration| within its
cap. Every comparison is written so that NaN fails it. The first failing sample in time is
reported; within a sample, in that order, lowest joint first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from collections.abc import Callable

import numpy as np

from app.exceptions import LimitViolation, RateLimitViolation, RomViolation, TwistViolation

POSITION_TOL_RAD = 3e-9          # round-off of the planned polynomials, nothing more
CAP_RTOL = 1e-9
_PACKED_MAX = 8192               # samples checked as one packed array; longer motions in chunks


@dataclass(frozen=True, eq=False)
class MotionEnvelope:
    """Angles q_lo..q_hi (dof,) in joint coordinates [rad]; caps qd_max, qdd_max (dof,)
    [rad/s, rad/s²] (None: not checked); the humerus twist ``twist(q)`` within twist_lo..twist_hi
    [rad] (``twist`` None: not checked). ``anatomical``: (offset, sign) (dof,) to report joint
    angles as the clinician reads them (None: joint coordinates), ``anatomical_range`` (lo, hi)
    the same range as the clinician set it (shown exactly, without round-off). ``label`` names
    the limits in messages."""

    joint_names: tuple[str, ...]
    q_lo: np.ndarray
    q_hi: np.ndarray
    qd_max: np.ndarray | None = None
    qdd_max: np.ndarray | None = None
    twist: Callable[[np.ndarray], np.ndarray] | None = None
    twist_lo: float = -math.inf
    twist_hi: float = math.inf
    anatomical: tuple[np.ndarray, np.ndarray] | None = None
    anatomical_range: tuple[np.ndarray, np.ndarray] | None = None
    label: str = "ROM limits"

    @classmethod
    def for_rom(cls, robot, rom) -> MotionEnvelope:
        """The patient's ROM profile (within the device limits) on ``robot``."""
        q_lo, q_hi = rom.q_bounds(robot)
        return cls(robot.joint_names, q_lo, q_hi, np.full(robot.dof, rom.max_velocity),
                   np.full(robot.dof, rom.max_acceleration), robot.humerus_twist,
                   float(rom.twist_lo), float(rom.twist_hi), anatomical_mapping(robot),
                   (np.asarray(rom.lo, float), np.asarray(rom.hi, float)))

    def widened(self, margin_rad: float, *, speed_factor: float = 1.0,
                label: str | None = None) -> MotionEnvelope:
        """Angles and twist widened by ``margin_rad``, velocities by ``speed_factor``, no
        acceleration cap: what the measurements may reach."""
        return replace(self, q_lo=self.q_lo - margin_rad, q_hi=self.q_hi + margin_rad,
                       qd_max=None if self.qd_max is None else self.qd_max * speed_factor,
                       qdd_max=None, twist_lo=self.twist_lo - margin_rad,
                       twist_hi=self.twist_hi + margin_rad,
                       anatomical_range=None if self.anatomical_range is None else (
                           self.anatomical_range[0] - margin_rad,
                           self.anatomical_range[1] + margin_rad),
                       label=label or f"{self.label} ± {math.degrees(margin_rad):g}°")

    # -- the check ---------------------------------------------------------------------------
    def check(self, t_s, q, qd=None, qdd=None) -> None:
        """Raise the :class:`LimitViolation` of the first sample outside the envelope."""
        violation = self.first_violation(t_s, q, qd, qdd)
        if violation is not None:
            raise violation

    def first_violation(self, t_s, q, qd=None, qdd=None) -> LimitViolation | None:
        """The first sample of q, qd, qdd ((n, dof) each; qd, qdd may be None) at times
        ``t_s`` ((n,), or None: no time applies) that leaves the envelope, as an exception to
        raise or report; None when every sample is inside."""
        hit = self.first_outside(t_s, q, qd, qdd)
        return None if hit is None else hit[1]

    def first_outside(self, t_s, q, qd=None, qdd=None) -> tuple[int, LimitViolation] | None:
        """:meth:`first_violation` with the index of the sample."""
        q = np.asarray(q, dtype=float)
        if q.ndim == 1:
            q = q[None]
        has_qd = qd is not None and self.qd_max is not None
        has_qdd = qdd is not None and self.qdd_max is not None
        if len(q) > _PACKED_MAX:
            return self._first_outside_long(t_s, q, qd if has_qd else None,
                                            qdd if has_qdd else None)
        # The fast path, every tick of the supervisor: one packed comparison (NaN fails it).
        parts = [q]
        if self.twist is not None:
            parts.append(np.asarray(self.twist(q), dtype=float)[:, None])
        if has_qd:
            parts.append(qd)
        if has_qdd:
            parts.append(qdd)
        x = np.concatenate(parts, axis=1) if len(parts) > 1 else q
        lo, hi = self._packed_bounds(has_qd, has_qdd)
        inside = x >= lo
        inside &= x <= hi
        if inside.all():
            return None
        quantities = [("angle", q, *self._span(0, q.shape[1], lo, hi))]
        column = q.shape[1]
        if self.twist is not None:
            quantities.append(("twist", x[:, column:column + 1],
                               *self._span(column, column + 1, lo, hi)))
            column += 1
        for name, values, present in (("velocity", qd, has_qd), ("acceleration", qdd, has_qdd)):
            if present:
                width = np.shape(values)[1]
                quantities.append((name, x[:, column:column + width],
                                   *self._span(column, column + width, lo, hi)))
                column += width
        firsts = [_first_outside(x, lo, hi) for _, x, lo, hi in quantities]
        k = min(firsts)
        t = None if t_s is None else float(np.asarray(t_s, dtype=float).reshape(-1)[k])
        for name, x, _, _ in quantities:
            row = x[k]
            if not np.all(np.isfinite(row)):
                j = -1 if name == "twist" else int(np.argmin(np.isfinite(row)))
                return k, self._violation("finite", j, float(row[max(j, 0)]), t)
        for (name, x, lo, hi), first in zip(quantities, firsts):
            if first == k:
                j = int(np.argmin((x[k] >= lo) & (x[k] <= hi)))
                return k, self._violation(name, j, float(x[k, j]), t)
        raise AssertionError("a sample outside the envelope was not found")   # unreachable

    def _first_outside_long(self, t_s, q, qd, qdd):
        """A long motion (a plan at 1 kHz): per quantity, min and max first, so nothing as large
        as the motion is allocated unless a sample is outside; then the packed search on the
        chunk that holds the first one."""
        twist = None if self.twist is None else np.asarray(self.twist(q), dtype=float)
        checks = [(q, self.q_lo - POSITION_TOL_RAD, self.q_hi + POSITION_TOL_RAD)]
        if twist is not None:
            checks.append((twist[:, None], self.twist_lo - POSITION_TOL_RAD,
                           self.twist_hi + POSITION_TOL_RAD))
        for values, cap in ((qd, self.qd_max), (qdd, self.qdd_max)):
            if values is not None:
                limit = np.asarray(cap, dtype=float) * (1.0 + CAP_RTOL)
                checks.append((np.asarray(values, dtype=float), -limit, limit))
        if all(np.all(x.min(axis=0) >= lo) and np.all(x.max(axis=0) <= hi)
               for x, lo, hi in checks):
            return None
        for start in range(0, len(q), _PACKED_MAX):
            window = slice(start, start + _PACKED_MAX)
            hit = self.first_outside(None if t_s is None else np.asarray(t_s)[window],
                                     q[window], None if qd is None else qd[window],
                                     None if qdd is None else qdd[window])
            if hit is not None:
                return start + hit[0], hit[1]
        raise AssertionError("a sample outside the envelope was not found")   # unreachable

    @staticmethod
    def _span(start: int, stop: int, lo: np.ndarray, hi: np.ndarray):
        return lo[start:stop], hi[start:stop]

    def _packed_bounds(self, has_qd: bool, has_qdd: bool) -> tuple[np.ndarray, np.ndarray]:
        """The bounds of the packed vector (angles, twist, velocities, accelerations), with the
        tolerances, made once per combination."""
        cache = self.__dict__.setdefault("_bounds_cache", {})
        key = (has_qd, has_qdd)
        if key not in cache:
            lo = [self.q_lo - POSITION_TOL_RAD]
            hi = [self.q_hi + POSITION_TOL_RAD]
            if self.twist is not None:
                lo.append([self.twist_lo - POSITION_TOL_RAD])
                hi.append([self.twist_hi + POSITION_TOL_RAD])
            for cap, present in ((self.qd_max, has_qd), (self.qdd_max, has_qdd)):
                if present:
                    limit = np.asarray(cap, dtype=float) * (1.0 + CAP_RTOL)
                    lo.append(-limit)
                    hi.append(limit)
            cache[key] = (np.concatenate(lo), np.concatenate(hi))
        return cache[key]

    def _violation(self, quantity: str, j: int, value: float, t: float | None
                   ) -> LimitViolation:
        if quantity == "finite":
            field = "humerus_twist" if j < 0 else self.joint_names[j]
            return LimitViolation(field, "finite", value, math.nan, math.nan, "", t_s=t,
                                  limit=self.label, si=(value, math.nan, math.nan))
        if quantity == "twist":
            return TwistViolation(math.degrees(value), math.degrees(self.twist_lo),
                                  math.degrees(self.twist_hi), t_s=t,
                                  si=(value, self.twist_lo, self.twist_hi))
        if quantity == "angle":
            lo, hi = float(self.q_lo[j]), float(self.q_hi[j])
            shown = [value, lo, hi]
            if self.anatomical is not None:
                offset, sign = self.anatomical
                shown = [float(offset[j] + sign[j] * v) for v in shown]
                shown[1:] = sorted(shown[1:])
                if self.anatomical_range is not None:
                    shown[1:] = [float(r[j]) for r in self.anatomical_range]
            return RomViolation(self.joint_names[j], *map(math.degrees, shown), t_s=t,
                                limit=self.label, si=(value, lo, hi))
        cap = float((self.qd_max if quantity == "velocity" else self.qdd_max)[j])
        unit = "deg/s" if quantity == "velocity" else "deg/s²"
        return RateLimitViolation(self.joint_names[j], quantity, math.degrees(abs(value)),
                                  math.degrees(cap), unit, t_s=t,
                                  si=(value, -cap, cap))


def anatomical_mapping(robot) -> tuple[np.ndarray, np.ndarray]:
    """(offset, sign) (dof,) of ``robot``: anatomical = offset + sign · q [rad]."""
    return (robot.anatomical_from_q(np.zeros(robot.dof)),
            robot.anatomical_from_q(np.ones(robot.dof)) - robot.anatomical_from_q(np.zeros(robot.dof)))


def _first_outside(x: np.ndarray, lo, hi) -> int:
    """The first row of x (n, m) with a value outside lo..hi (or NaN), else n."""
    bad = ~np.all((x >= lo) & (x <= hi), axis=1)
    k = int(bad.argmax())
    return k if bad[k] else len(x)
