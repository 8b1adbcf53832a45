"""The arm's weight as the supervisor subtracts it: the patient's model, re-evaluated on a grid.

The weight of the arm at each joint changes slowly with the pose, so it is evaluated once every
``WEIGHT_GRID_S`` of driver time (the first sample in each grid cell) and held for the cell's
other samples. Holding it for 4 ms misses at most ``|dg/dq| · speed · 4 ms``: under 0.05 N·m for
a 150 kg arm at the 20°/s default velocity cap (|dg/dq| ≤ 27 N·m/rad at the shoulder), against
limits of 3 N·m and more. The grid is in driver time, so a block of samples and the same samples
one at a time get the same values; it saves three quarters of the model's cost at 1 kHz. Which
samples start a cell, and the holding, are compiled passes over the block (no temporaries).
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np
from numba import types

WEIGHT_GRID_S = 0.004


@numba.njit(types.float64(types.float64[::1], types.float64, types.float64, types.boolean[::1]),
            cache=True)
def _fresh(t_s: np.ndarray, grid_s: float, cell: float, fresh: np.ndarray) -> float:                 # pragma: no cover - compiled
    # fresh[i]: sample i starts a new grid cell (a NaN cell, before or now: always); returns
    # the last sample's cell
    for i in range(t_s.shape[0]):
        now = np.floor(t_s[i] / grid_s)
        fresh[i] = now != cell
        cell = now
    return cell


@numba.njit([types.void(types.float64[::1], types.Array(types.float64, 2, "C", readonly=ro),
                        types.boolean[::1], types.float64[:, ::1]) for ro in (False, True)],
            cache=True)
def _hold(held: np.ndarray, evaluated: np.ndarray, fresh: np.ndarray, out: np.ndarray) -> None:               # pragma: no cover - compiled
    # out[i]: the weight evaluated at the latest fresh sample up to i (``held`` before any)
    k = -1
    for i in range(fresh.shape[0]):
        k += fresh[i]
        for j in range(out.shape[1]):
            out[i, j] = held[j] if k < 0 else evaluated[k, j]


class HeldArmWeight:
    """``model``: q (n, dof) -> the arm's weight at each joint (n, dof) [N·m]."""

    def __init__(self, model: Callable[[np.ndarray], np.ndarray], dof: int,
                 grid_s: float = WEIGHT_GRID_S):
        self.model, self.dof, self.grid_s = model, dof, float(grid_s)
        self.reset()

    def reset(self) -> None:
        self._cell = np.nan                 # no sample yet: the next one is evaluated
        self._held = np.zeros(self.dof)

    def update(self, t_s: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The weight at each of the samples (t_s (n,) [s], q (n, dof) [rad]) in order."""
        t_s = np.ascontiguousarray(t_s, dtype=np.float64).reshape(-1)
        fresh = np.empty(len(t_s), dtype=np.bool_)
        self._cell = _fresh(t_s, self.grid_s, self._cell, fresh)
        evaluated = np.ascontiguousarray(self.model(q[fresh]), dtype=np.float64).reshape(
            -1, self.dof)
        weights = np.empty((len(t_s), self.dof))
        _hold(self._held, evaluated, fresh, weights)
        if len(evaluated):
            self._held = evaluated[-1].copy()
        return weights
