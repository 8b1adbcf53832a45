"""Time scaling: stretch move durations until the velocity and acceleration caps hold.

Stretching a move by f divides its speeds by f and its accelerations by f²; the through values
at its keyframes change with it, so the stretch is repeated a few times, each move by what its own
exact peaks ask. A last uniform stretch of every move closes any remainder: the planner's through
values scale exactly with a uniform stretch, so after it every peak is within its cap. Durations
are only ever lengthened, never shortened, and the result reports by how much.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from app.trajectory.keyframes import remove_overshoot, through_values

_ROUNDS = 6


class TimeScaling(NamedTuple):
    """Moves (K-1,) [s] as asked and as planned, and velocities/accelerations (K, dof) at the
    keyframes for the planned durations."""

    nominal_s: np.ndarray
    moving_s: np.ndarray
    v: np.ndarray
    a: np.ndarray

    @property
    def stretched(self) -> bool:
        return bool(np.any(self.moving_s > self.nominal_s * (1 + 1e-12)))


def fit_to_caps(q: np.ndarray, nominal_s: np.ndarray, stop: np.ndarray, *,
                max_velocity: float, max_acceleration: float) -> TimeScaling:
    """Keyframes q (K, dof) [rad], nominal moves (K-1,) [s] -> durations meeting the caps
    [rad/s], [rad/s²]."""
    moving = np.asarray(nominal_s, dtype=float).copy()
    for _ in range(_ROUNDS):
        v, a, factor = _through(q, moving, stop, max_velocity, max_acceleration)
        if np.all(factor <= 1.0):
            return TimeScaling(np.asarray(nominal_s, float), moving, v, a)
        moving = moving * np.maximum(factor, 1.0)
    v, a, factor = _through(q, moving, stop, max_velocity, max_acceleration)
    worst = float(factor.max())
    if worst > 1.0:
        moving = moving * worst
        v, a = v / worst, a / (worst * worst)
    return TimeScaling(np.asarray(nominal_s, float), moving, v, a)


def _through(q: np.ndarray, moving: np.ndarray, stop: np.ndarray, max_velocity: float,
             max_acceleration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Through values for these durations, and per move (K-1,) the stretch that would bring
    its own peaks to the caps."""
    v, a, (speed, acceleration) = remove_overshoot(q, moving, *through_values(q, moving, stop))
    factor = np.maximum(speed.max(axis=1) / max_velocity,
                        np.sqrt(acceleration.max(axis=1) / max_acceleration))
    return v, a, factor
