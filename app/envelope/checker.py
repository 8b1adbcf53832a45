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

import numba
import numpy as np
from numba import types
from numpy.typing import ArrayLike, NDArray

from app.envelope.readers import AnatomicalRobot, EnvelopeRom, RobotT
from app.exceptions import LimitViolation, RateLimitViolation, RomViolation, TwistViolation

POSITION_TOL_RAD = 3e-9          # round-off of the planned polynomials, nothing more
CAP_RTOL = 1e-9

_vec = types.float64[::1]


_CHUNK = 64                      # rows the compiled search checks column by column at a time

FloatArray = NDArray[np.float64]


@numba.njit(cache=True)
def _column(x: FloatArray, j: int, start: int, stop: int, lo: float, hi: float,
            ok: NDArray[np.bool_]) -> None:           # pragma: no cover - compiled
    # ok[i - start] &= lo <= x[i, j] <= hi over the chunk's rows (NaN fails it)
    for i in range(start, stop):
        v = x[i, j]
        ok[i - start] &= (v >= lo) & (v <= hi)


@numba.njit([types.intp(_vec, _vec, m, _vec, m, types.intp, m, types.intp)
             for m in (types.float64[:, ::1], types.float64[::1, :], types.float64[:, :])],
            cache=True)
def first_row_outside(lo: FloatArray, hi: FloatArray, a: FloatArray, twist: FloatArray,
                      b: FloatArray, b_width: int, c: FloatArray,
                      c_width: int) -> int:           # pragma: no cover - compiled
    """The first row i of the packed vector [a[i], twist[i], b[i, :b_width], c[i, :c_width]]
    with a value outside lo..hi (NaN: outside), else len(a): the numpy packed comparison of
    :meth:`MotionEnvelope.first_outside_packed`, column for column in its order. a, b, c
    (n, ·) share one layout, C, F or strided (an absent one: a again, width 0); twist (n,) or
    (0,). Chunks of rows are checked column by column, so that either layout streams."""
    n: int = a.shape[0]          # a local annotation: no bytecode, numba compiles the same
    ok = np.empty(_CHUNK, np.bool_)
    twist_col = a.shape[1]
    for start in range(0, n, _CHUNK):
        stop = min(n, start + _CHUNK)
        ok[:] = True
        for j in range(a.shape[1]):
            _column(a, j, start, stop, lo[j], hi[j], ok)
        col = twist_col
        if twist.shape[0]:
            for i in range(start, stop):
                ok[i - start] &= (twist[i] >= lo[col]) & (twist[i] <= hi[col])
            col += 1
        for j in range(b_width):
            _column(b, j, start, stop, lo[col + j], hi[col + j], ok)
        col += b_width
        for j in range(c_width):
            _column(c, j, start, stop, lo[col + j], hi[col + j], ok)
        for i in range(stop - start):
            if not ok[i]:
                return start + i
    return n


@dataclass(frozen=True, eq=False)
class MotionEnvelope:
    """Angles q_lo..q_hi (dof,) in joint coordinates [rad]; caps qd_max, qdd_max (dof,)
    [rad/s, rad/s²] (None: not checked); the humerus twist ``twist(q)`` within twist_lo..twist_hi
    [rad] (``twist`` None: not checked). ``anatomical``: (offset, sign) (dof,) to report joint
    angles as the clinician reads them (None: joint coordinates), ``anatomical_range`` (lo, hi)
    the same range as the clinician set it (shown exactly, without round-off). ``label`` names
    the limits in messages."""

    joint_names: tuple[str, ...]
    q_lo: FloatArray
    q_hi: FloatArray
    qd_max: FloatArray | None = None
    qdd_max: FloatArray | None = None
    twist: Callable[[FloatArray], FloatArray] | None = None
    twist_lo: float = -math.inf
    twist_hi: float = math.inf
    anatomical: tuple[FloatArray, FloatArray] | None = None
    anatomical_range: tuple[FloatArray, FloatArray] | None = None
    label: str = "ROM limits"

    @classmethod
    def for_rom(cls, robot: RobotT, rom: EnvelopeRom[RobotT]) -> MotionEnvelope:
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
    def check(self, t_s: ArrayLike | None, q: ArrayLike, qd: ArrayLike | None = None,
              qdd: ArrayLike | None = None) -> None:
        """Raise the :class:`LimitViolation` of the first sample outside the envelope."""
        violation = self.first_violation(t_s, q, qd, qdd)
        if violation is not None:
            raise violation

    def first_violation(self, t_s: ArrayLike | None, q: ArrayLike, qd: ArrayLike | None = None,
                        qdd: ArrayLike | None = None) -> LimitViolation | None:
        """The first sample of q, qd, qdd ((n, dof) each; qd, qdd may be None) at times
        ``t_s`` ((n,), or None: no time applies) that leaves the envelope, as an exception to
        raise or report; None when every sample is inside."""
        hit = self.first_outside(t_s, q, qd, qdd)
        return None if hit is None else hit[1]

    def first_outside(self, t_s: ArrayLike | None, q: ArrayLike, qd: ArrayLike | None = None,
                      qdd: ArrayLike | None = None) -> tuple[int, LimitViolation] | None:
        """:meth:`first_violation` with the index of the sample."""
        q_rows = _sample_rows(q)
        has_qd = qd is not None and self.qd_max is not None
        has_qdd = qdd is not None and self.qdd_max is not None
        if not len(q_rows):
            return None
        # Every tick of the supervisor and every sample of a plan: the packed comparison,
        # compiled, finds the first sample outside (NaN fails it) without copying the samples
        # into one packed array; the numpy path then names what that sample broke.
        rates: list[FloatArray] = [np.asarray(x, dtype=float).reshape(len(q_rows), -1)
                                   if present else q_rows
                                   for x, present in ((qd, has_qd), (qdd, has_qdd))]
        rows = one_layout([q_rows, *rates])
        twist = (np.ascontiguousarray(self.twist(q_rows), dtype=float).reshape(-1)
                 if self.twist is not None else np.empty(0))
        lo, hi = self._packed_bounds(has_qd, has_qdd)
        k = first_row_outside(lo, hi, rows[0], twist, rows[1], rows[1].shape[1] * has_qd,
                              rows[2], rows[2].shape[1] * has_qdd)
        qd_rows, qdd_rows = rates
        if k == len(q_rows):
            return None
        row = slice(k, k + 1)
        hit = self.first_outside_packed(None if t_s is None else np.asarray(t_s).reshape(-1)[row],
                                        q_rows[row], qd_rows[row] if has_qd else None,
                                        qdd_rows[row] if has_qdd else None)
        if hit is None:          # unreachable: the numpy path finds the sample the compiled did
            raise AssertionError(f"sample {k} outside the envelope was not named")
        return k, hit[1]

    def first_outside_packed(self, t_s: ArrayLike | None, q: ArrayLike,
                             qd: ArrayLike | None = None, qdd: ArrayLike | None = None
                             ) -> tuple[int, LimitViolation] | None:
        """:meth:`first_outside` in numpy alone, one packed array of the samples (the compiled
        search's reference, and what names the violation of the sample it finds)."""
        q_rows = _sample_rows(q)
        has_qd = qd is not None and self.qd_max is not None
        has_qdd = qdd is not None and self.qdd_max is not None
        parts: list[ArrayLike] = [q_rows]
        if self.twist is not None:
            parts.append(np.asarray(self.twist(q_rows), dtype=float)[:, None])
        if has_qd and qd is not None:           # has_qd implies qd is not None
            parts.append(qd)
        if has_qdd and qdd is not None:
            parts.append(qdd)
        x: FloatArray = np.concatenate(parts, axis=1) if len(parts) > 1 else q_rows
        lo, hi = self._packed_bounds(has_qd, has_qdd)
        inside = x >= lo
        inside &= x <= hi
        if inside.all():
            return None
        quantities = [("angle", q_rows, *self._span(0, q_rows.shape[1], lo, hi))]
        column = q_rows.shape[1]
        if self.twist is not None:
            quantities.append(("twist", x[:, column:column + 1],
                               *self._span(column, column + 1, lo, hi)))
            column += 1
        for name, values, present in (("velocity", qd, has_qd), ("acceleration", qdd, has_qdd)):
            if present and values is not None:  # present implies values is not None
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

    @staticmethod
    def _span(start: int, stop: int, lo: FloatArray,
              hi: FloatArray) -> tuple[FloatArray, FloatArray]:
        return lo[start:stop], hi[start:stop]

    def _packed_bounds(self, has_qd: bool, has_qdd: bool) -> tuple[FloatArray, FloatArray]:
        """The bounds of the packed vector (angles, twist, velocities, accelerations), with the
        tolerances, made once per combination."""
        cache: dict[tuple[bool, bool], tuple[FloatArray, FloatArray]] = \
            self.__dict__.setdefault("_bounds_cache", {})
        key = (has_qd, has_qdd)
        if key not in cache:
            lo: list[ArrayLike] = [self.q_lo - POSITION_TOL_RAD]
            hi: list[ArrayLike] = [self.q_hi + POSITION_TOL_RAD]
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
        caps = self.qd_max if quantity == "velocity" else self.qdd_max
        assert caps is not None, f"{quantity} checked without its cap"
        cap = float(caps[j])
        unit = "deg/s" if quantity == "velocity" else "deg/s²"
        return RateLimitViolation(self.joint_names[j], quantity, math.degrees(abs(value)),
                                  math.degrees(cap), unit, t_s=t,
                                  si=(value, -cap, cap))


def one_layout(arrays: list[FloatArray]) -> list[FloatArray]:
    """The arrays as they are when all are C- or all F-contiguous float64 (the compiled
    search takes either), else C-contiguous copies."""
    if all(x.dtype == np.float64 and x.flags.c_contiguous for x in arrays):
        return arrays
    if all(x.dtype == np.float64 and x.flags.f_contiguous and not x.flags.c_contiguous
           for x in arrays):
        return arrays
    if all(x.dtype == np.float64 and not (x.flags.f_contiguous or x.flags.c_contiguous)
           for x in arrays):
        return arrays
    return [np.ascontiguousarray(x, dtype=np.float64) for x in arrays]


def anatomical_mapping(robot: AnatomicalRobot) -> tuple[FloatArray, FloatArray]:
    """(offset, sign) (dof,) of ``robot``: anatomical = offset + sign · q [rad]."""
    return (robot.anatomical_from_q(np.zeros(robot.dof)),
            robot.anatomical_from_q(np.ones(robot.dof)) - robot.anatomical_from_q(np.zeros(robot.dof)))


def _sample_rows(q: ArrayLike) -> FloatArray:
    """q as (n, dof) float rows (one sample (dof,) as a row)."""
    rows = np.asarray(q, dtype=float)
    return rows[None] if rows.ndim == 1 else rows


def _first_outside(x: FloatArray, lo: FloatArray, hi: FloatArray) -> int:
    """The first row of x (n, m) with a value outside lo..hi (or NaN), else n."""
    bad = ~np.all((x >= lo) & (x <= hi), axis=1)
    k = int(bad.argmax())
    return k if bad[k] else len(x)
