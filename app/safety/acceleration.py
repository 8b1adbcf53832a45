"""The joint acceleration the supervisor checks: estimated from the measured velocities.

``a <- (1 - f) a + f (qd - qd_prev) / dt`` with ``f = dt / (tau + dt)``: a first-order low pass
(time constant ``tau``) of the finite difference over ``dt``, the time since the last accepted
sample. A sample that is not later than that one (the same sample read twice, a clock that went
back, a non-finite time) is skipped. A late tick spans several periods and gets a larger ``f``.

Over a block of samples the recurrence is solved in closed form, vectorised:
``a_i = D_i (a_prev + sum_{m <= i} f_m g_m / D_m)`` with ``D_i = prod_{j <= i} (1 - f_j)`` and
``g`` the finite differences. ``D`` is built in log space in chunks of ``_CHUNK`` samples, each
step's decay floored at e^-10 (a gap of over 400 time constants; the past then weighs under 5e-5
either way), so that ``1 / D`` stays finite; a block whose decays add up to no less than
``_LOG_SPAN`` (e^-600: ``1 / D`` far from overflow) is solved as one chunk, as a dry run's long
blocks at the control rate are (1 ms steps of a 20 ms filter decay by e^-0.05 each). The
solution is the recurrence's to rounding either way (tested against it sample by sample). A
non-finite sample spoils the estimate from itself on, never before it.
"""

from __future__ import annotations

import numpy as np

_CHUNK = 64                 # samples solved together: 64 steps of at most e^-10 stay finite
_LOG_DECAY_FLOOR = -10.0
_LOG_SPAN = -600.0          # decay a chunk may span: 1 / D <= e^600, far below overflow


class MeasuredAcceleration:
    """The low-passed acceleration of ``dof`` joints, ``time_constant_s`` [s]."""

    def __init__(self, dof: int, time_constant_s: float = 0.02):
        self.dof, self.time_constant_s = dof, float(time_constant_s)
        self.reset()

    def reset(self) -> None:
        self._t_last = -np.inf
        self._qd_last: np.ndarray | None = None
        self._a = np.zeros(self.dof)

    def update(self, t_s: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The estimate at each of the samples (t_s (n,) [s], qd (n, dof) [rad/s]) in order,
        (n, dof) [rad/s²]; the filter moves on past them."""
        n = len(t_s)
        t_before = np.fmax.accumulate(np.concatenate(((self._t_last,), t_s)))[:-1]
        accepted = t_s > t_before
        every = accepted.all()
        if every:                               # the usual case: every sample is new
            t, v, t_prev = t_s, qd, t_before
        else:
            taken = np.flatnonzero(accepted)
            if taken.size == 0:
                return np.broadcast_to(self._a, (n, self.dof))
            t, v, t_prev = t_s[taken], qd[taken], t_before[taken]
        first = self._qd_last is None
        v_before = np.concatenate((v[:1] if first else self._qd_last[None], v[:-1]))
        dt = t - t_prev
        if first:
            dt[0] = 1.0                      # the first sample only starts the filter
        f = dt / (self.time_constant_s + dt)
        if first:
            f[0] = 0.0
        with np.errstate(invalid="ignore"):      # inf - inf: NaN, which fails every check
            g = (v - v_before) / dt[:, None]
        step = f[:, None] * g
        log_decay = np.maximum(np.log1p(-f), _LOG_DECAY_FLOOR)
        a = np.empty_like(step)
        a_prev = self._a
        size = len(f) if log_decay.sum() >= _LOG_SPAN else _CHUNK      # NaN: small chunks
        for lo in range(0, len(f), size):
            chunk = slice(lo, lo + size)
            decay = np.exp(np.cumsum(log_decay[chunk]))[:, None]
            a[chunk] = decay * (a_prev + np.cumsum(step[chunk] / decay, axis=0))
            a_prev = a[chunk][-1]
        # Each sample carries the estimate of the last accepted sample up to it.
        held = a if every else np.concatenate((self._a[None], a))[np.cumsum(accepted)]
        self._t_last, self._qd_last, self._a = float(t[-1]), v[-1].copy(), a[-1].copy()
        return held
