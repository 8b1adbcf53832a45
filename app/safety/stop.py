"""The protective stop: decelerate every joint to rest without leaving the allowed range."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class StopMotion(NamedTuple):
    """Set-points of a stop, one row per control period: q (n, dof) [rad], qd (n, dof) [rad/s]."""

    q: np.ndarray
    qd: np.ndarray


def decelerate_to_hold(q0: np.ndarray, qd0: np.ndarray, *, q_lo: np.ndarray, q_hi: np.ndarray,
                       decel: np.ndarray, emergency_decel: np.ndarray | float,
                       period_s: float) -> StopMotion:
    """From set-point (q0, qd0), brake each joint at ``decel`` [rad/s²] to rest, then hold.

    A joint whose braking distance would cross its limit brakes harder, just enough to stop at
    the limit, up to ``emergency_decel`` (per joint, or one for all); beyond that it stops at once (the servo holds q0).
    The motion is monotone per joint, so it never overshoots its resting point. Returns at least
    one row: the final hold.
    """
    q0 = np.clip(np.asarray(q0, float), q_lo, q_hi)
    qd0 = np.asarray(qd0, float)
    speed = np.abs(qd0)
    direction = np.sign(qd0)
    room = np.where(direction > 0, q_hi - q0, q0 - q_lo)
    needed = speed * speed / (2.0 * decel)
    with np.errstate(divide="ignore", invalid="ignore"):
        harder = np.where(room > 0, speed * speed / (2.0 * room), np.inf)
    a = np.where(needed <= room, decel, harder)
    a = np.where(speed > 0, a, decel)
    at_once = a > emergency_decel
    a = np.where(at_once, np.inf, a)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_stop = np.where(speed > 0, speed / a, 0.0)
    n = int(np.ceil(t_stop.max() / period_s)) + 1 if np.isfinite(t_stop).all() else 1
    t = np.arange(1, n + 1)[:, None] * period_s
    tc = np.minimum(t, t_stop)
    a_signed = np.where(np.isfinite(a), a, 0.0) * direction
    q = q0 + qd0 * tc - 0.5 * a_signed * tc * tc
    qd = np.where(t < t_stop, qd0 - a_signed * t, 0.0)
    q[:, at_once] = q0[at_once]
    qd[:, at_once] = 0.0
    q = np.clip(q, q_lo, q_hi)
    qd[-1] = 0.0
    return StopMotion(q=q, qd=qd)
