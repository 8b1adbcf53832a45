"""The joint acceleration the supervisor checks: estimated from the measured velocities.

``a <- (1 - f) a + f (qd - qd_prev) / dt`` with ``f = dt / (tau + dt)``: a first-order low pass
(time constant ``tau``) of the finite difference over ``dt``, the time since the last accepted
sample. A sample that is not later than that one (the same sample read twice, a clock that went
back, a non-finite time) is skipped. A late tick spans several periods and gets a larger ``f``.

The recurrence itself runs, compiled, over a block of samples (one call a block; issue 16: the
closed-form vectorised solution it replaces cost 0.15 µs a dry-run tick in numpy temporaries),
so a block and the same samples one at a time give the same estimate bit for bit. A non-finite
sample spoils the estimate from itself on, never before it.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types

_vec = types.float64[::1]
_FILTER_SIG = types.void(types.float64[::1], types.float64[:, ::1], types.float64, _vec, _vec,
                         _vec, types.float64[:, ::1])


@numba.njit(_FILTER_SIG, cache=True)
def _filter(t_s: np.ndarray, qd: np.ndarray, tau: float, t_last: np.ndarray,
            qd_last: np.ndarray, a: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    # t_last[0]: the last accepted sample's time, -inf before the first (which only starts
    # the filter: f = 0, yet a non-finite velocity spoils it as any later one would)
    last = t_last[0]
    for i in range(t_s.shape[0]):
        t = t_s[i]
        if t > last:                                  # NaN: never
            if last == -np.inf:
                for j in range(a.shape[0]):
                    a[j] = a[j] + 0.0 * (qd[i, j] - qd[i, j])
                    qd_last[j] = qd[i, j]
            else:
                dt = t - last
                f = dt / (tau + dt)
                for j in range(a.shape[0]):
                    a[j] = (1.0 - f) * a[j] + f * ((qd[i, j] - qd_last[j]) / dt)
                    qd_last[j] = qd[i, j]
            last = t
        for j in range(a.shape[0]):
            out[i, j] = a[j]
    t_last[0] = last


class MeasuredAcceleration:
    """The low-passed acceleration of ``dof`` joints, ``time_constant_s`` [s]."""

    def __init__(self, dof: int, time_constant_s: float = 0.02):
        self.dof, self.time_constant_s = dof, float(time_constant_s)
        self.reset()

    def reset(self) -> None:
        self._t_last = np.full(1, -np.inf)
        self._qd_last = np.zeros(self.dof)
        self._a = np.zeros(self.dof)

    def update(self, t_s: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """The estimate at each of the samples (t_s (n,) [s], qd (n, dof) [rad/s]) in order,
        (n, dof) [rad/s²]; the filter moves on past them."""
        t_s = np.ascontiguousarray(t_s, dtype=np.float64).reshape(-1)
        qd = np.ascontiguousarray(qd, dtype=np.float64).reshape(len(t_s), self.dof)
        out = np.empty((len(t_s), self.dof))
        _filter(t_s, qd, self.time_constant_s, self._t_last, self._qd_last, self._a, out)
        return out
