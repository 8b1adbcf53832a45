"""The control-rate check of a long trajectory at the cost of its segments, not its samples.

A sample of a quintic segment lies between the segment's exact extremes
(:meth:`PiecewiseQuintic.bounds`: q, |qd|, |qdd|), and so does its humerus twist, which is linear
in q (:attr:`HumerusTwist.linear_form`), so the twist of a segment is a quintic whose exact
extremes come from the same root finder. A segment whose extremes are inside the envelope (no
tolerance, NaN fails) therefore has every control-rate sample inside it; only the other segments
are sampled, and their samples are checked by the one limit checker
(:class:`app.envelope.MotionEnvelope`), in time order. So the answer, accepted or the first
violating sample with its field, value, allowed range and time, is the one the check of every
sample gives (tested against it), at O(segments) for a motion that fits: a 30-minute session
is checked in milliseconds instead of a second.
"""

from __future__ import annotations

import numpy as np

from app.trajectory.rom import RomProfile
from app.kinematics import Robot
from app.envelope import MotionEnvelope
from app.trajectory.extrema import polynomial_range
from app.trajectory.piecewise import PiecewiseQuintic, sample_count, sample_window

_WINDOW = 65536           # samples of flagged segments checked at a time


Extremes = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float]


def check_by_extremes(trajectory: PiecewiseQuintic, robot: Robot, rom: RomProfile,
                      rate_hz: float) -> tuple[Extremes, int]:
    """Raise the first :class:`LimitViolation` of ``trajectory`` sampled at ``rate_hz``
    against ``rom`` on ``robot``; else ((anatomical min, max, speed, acceleration (dof,),
    twist min, max): the exact extremes reached, samples checked)."""
    envelope = MotionEnvelope.for_rom(robot, rom)
    bounds = trajectory.bounds()
    twist_lo, twist_hi = _twist_range(trajectory, robot)
    inside = ((bounds.q_min >= envelope.q_lo).all(axis=1)
              & (bounds.q_max <= envelope.q_hi).all(axis=1)
              & (bounds.speed <= envelope.qd_max).all(axis=1)
              & (bounds.acceleration <= envelope.qdd_max).all(axis=1)
              & (twist_lo >= envelope.twist_lo) & (twist_hi <= envelope.twist_hi))
    checked = _check_segments(trajectory, envelope, np.flatnonzero(~inside), rate_hz)
    anatomical = robot.anatomical_from_q(np.stack([bounds.q_min.min(axis=0),
                                                   bounds.q_max.max(axis=0)]))
    reached = (anatomical.min(axis=0), anatomical.max(axis=0), bounds.speed.max(axis=0),
               bounds.acceleration.max(axis=0), float(twist_lo.min()), float(twist_hi.max()))
    return reached, checked


def _twist_range(trajectory: PiecewiseQuintic, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Per segment (S,): the exact min and max of the humerus twist [rad]."""
    weights, bias = robot.humerus_twist.linear_form
    c = trajectory.coefficients @ weights                   # (S, 6) in normalised time
    c[:, 0] += bias
    return polynomial_range(c)


def _check_segments(trajectory: PiecewiseQuintic, envelope: MotionEnvelope, segments: np.ndarray,
                    rate_hz: float) -> int:
    """Check the control-rate samples of ``segments`` (ascending), with a sample either side;
    how many were checked."""
    n = sample_count(trajectory.duration_s, rate_hz)
    runs: list[list[int]] = []
    for k in segments:
        lo = max(0, int(np.floor(trajectory.start_s[k] * rate_hz)) - 1)
        hi = min(n, int(np.ceil(trajectory.breaks_s[k + 1] * rate_hz)) + 2)
        if runs and lo <= runs[-1][1]:
            runs[-1][1] = max(runs[-1][1], hi)
        else:
            runs.append([lo, hi])
    checked = 0
    for lo, hi in runs:
        for start in range(lo, hi, _WINDOW):
            t = sample_window(trajectory.duration_s, rate_hz, start, min(hi, start + _WINDOW))
            q, qd, qdd = (block.T for block in trajectory.channels(t))
            envelope.check(t, q, qd, qdd)
            checked += t.size
    return checked
