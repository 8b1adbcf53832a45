"""The arm's weight as the supervisor subtracts it: the patient's model, re-evaluated on a grid.

The weight of the arm at each joint changes slowly with the pose, so it is evaluated once every
``WEIGHT_GRID_S`` of driver time (the first sample in each grid cell) and held for the cell's
other samples. Holding it for 4 ms misses at most ``|dg/dq| · speed · 4 ms``: under 0.05 N·m for
a 150 kg arm at the 20°/s default velocity cap (|dg/dq| ≤ 27 N·m/rad at the shoulder), against
limits of 3 N·m and more. The grid is in driver time, so a block of samples and the same samples
one at a time get the same values; it saves three quarters of the model's cost at 1 kHz.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

WEIGHT_GRID_S = 0.004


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
        cells = np.floor(t_s / self.grid_s)
        fresh = cells != np.concatenate(((self._cell,), cells[:-1]))    # NaN: always fresh
        table = np.concatenate((self._held[None], self.model(q[fresh])))
        weights = table[np.cumsum(fresh)]
        self._cell, self._held = cells[-1], table[-1].copy()
        return weights
