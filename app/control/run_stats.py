"""A run's headline statistics, kept up to date as the recording grows (issue 16).

The run summary used to stack the whole recording and reduce it a dozen times over at the end
of a run (0.3-0.4 µs a tick of a dry run). :class:`RunStats` instead folds each block of
recorded samples into per-joint extremes and sums in one compiled pass as the block is
recorded, so the summary reads a few (dof,) vectors. The extremes are the arrays' own (NaN
propagates, as numpy's ``max`` does); the tracking error's sum of squares is summed in sample
order, so the RMS equals numpy's mean to rounding.
"""

from __future__ import annotations

import numba
import numpy as np
from numba import types
from numpy.typing import NDArray

from app.motion.samples import PHASES

_MOTION, _STOP = PHASES.index("motion"), PHASES.index("stop")
_f8 = types.float64
_SIG = types.void(types.int8[::1], _f8[:, :], _f8[:, :], _f8[:, :], _f8[:, :], _f8[:, :],
                  types.int64, types.int64, _f8[:, ::1], types.int64[::1])


@numba.njit(cache=True)
def _larger(m: float, v: float) -> float:            # pragma: no cover - compiled
    return v if (v > m or v != v) else m             # NaN wins, as in numpy's max


@numba.njit(cache=True)
def _smaller(m: float, v: float) -> float:           # pragma: no cover - compiled
    return v if (v < m or v != v) else m


@numba.njit(_SIG, cache=True)
def _fold(phase: NDArray[np.int8], q: NDArray[np.float64], qd: NDArray[np.float64],
          q_cmd: NDArray[np.float64], tau_motor: NDArray[np.float64],
          tau_interaction: NDArray[np.float64], motion: int, stop: int,
          acc: NDArray[np.float64],
          counts: NDArray[np.int64]) -> None:        # pragma: no cover - compiled
    # acc rows: q min, q max, |qd| max, |tau_motor| max, |tau_interaction| max,
    # tracking error (q_cmd - q) sum of squares and |.| max over the motion phase
    for i in range(q.shape[0]):
        moving = phase[i] == motion
        counts[0] += moving
        counts[1] += phase[i] == stop
        for j in range(q.shape[1]):
            x = q[i, j]
            acc[0, j] = _smaller(acc[0, j], x)
            acc[1, j] = _larger(acc[1, j], x)
            acc[2, j] = _larger(acc[2, j], abs(qd[i, j]))
            acc[3, j] = _larger(acc[3, j], abs(tau_motor[i, j]))
            acc[4, j] = _larger(acc[4, j], abs(tau_interaction[i, j]))
            if moving:
                e = q_cmd[i, j] - x
                acc[5, j] += e * e
                acc[6, j] = _larger(acc[6, j], abs(e))


class RunStats:
    """Per joint over the samples folded in: ``q_min``, ``q_max`` [rad], ``speed_max`` (|qd|)
    [rad/s], ``torque_max`` (|tau_motor|), ``interaction_max`` (|tau_interaction|) [N·m],
    ``tracking_sq_sum`` [rad²] and ``tracking_max`` [rad] of q_cmd - q over the motion phase;
    ``motion_samples`` and ``stop_samples``: how many samples are in those phases;
    ``samples`` in all; ``t_first_s``, ``t_last_s``: the first and the last sample's time
    (NaN before any)."""

    def __init__(self, dof: int):
        self._acc = np.zeros((7, dof))
        self._acc[0], self._acc[1] = np.inf, -np.inf
        self._counts = np.zeros(2, dtype=np.int64)
        self.t_first_s = self.t_last_s = np.nan
        self.samples = 0

    def add(self, block: dict[str, np.ndarray]) -> None:
        """Fold in a recorded block (the recording's arrays: phase (n,), q, qd, q_cmd,
        tau_motor, tau_interaction (n, dof))."""
        t_s = block["t_s"]
        if not len(t_s):
            return
        if not self.samples:
            self.t_first_s = float(t_s[0])
        self.t_last_s = float(t_s[-1])
        self.samples += len(t_s)
        phase = np.ascontiguousarray(block["phase"], dtype=np.int8)
        q, qd, q_cmd, tau_motor, tau_interaction = (
            np.asarray(block[k], dtype=float)
            for k in ("q", "qd", "q_cmd", "tau_motor", "tau_interaction"))
        _fold(phase, q, qd, q_cmd, tau_motor, tau_interaction, _MOTION, _STOP, self._acc,
              self._counts)

    q_min = property(lambda self: self._acc[0].copy())
    q_max = property(lambda self: self._acc[1].copy())
    speed_max = property(lambda self: self._acc[2].copy())
    torque_max = property(lambda self: self._acc[3].copy())
    interaction_max = property(lambda self: self._acc[4].copy())
    tracking_sq_sum = property(lambda self: self._acc[5].copy())
    tracking_max = property(lambda self: self._acc[6].copy())
    motion_samples = property(lambda self: int(self._counts[0]))
    stop_samples = property(lambda self: int(self._counts[1]))
