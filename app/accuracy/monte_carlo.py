"""Seeded Monte-Carlo estimate of the pose-error covariance, through the exact kinematics.

Each draw perturbs every D-H parameter independently, normally distributed with the budget as
standard deviation (what ``rss`` assumes), and runs the whole motion through perturbed forward
kinematics. It validates ``rss``: for small budgets the two agree within sampling error; for
large ones the gap shows the nonlinearity the first-order covariance leaves out.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from app.accuracy.perturbed_fk import dh_table, pose_deviation, pose_from_dh
from app.accuracy.inputs import check_count
from app.kinematics import Robot

_CONFIGS_PER_CHUNK = 500_000


class MonteCarloEstimate(NamedTuple):
    """mean (n, 6) and covariance (n, 6, 6) of the pose error over ``draws`` draws (``seed``);
    rows/columns [m] x, y, z then [rad] alpha, beta, gamma (NaN at gimbal-locked samples)."""

    mean: NDArray[np.float64]
    covariance: NDArray[np.float64]
    draws: int
    seed: int

    @property
    def std(self) -> NDArray[np.float64]:
        """Standard deviation (n, 6) of each pose component."""
        return np.sqrt(np.diagonal(self.covariance, axis1=-2, axis2=-1))


def monte_carlo_covariance(robot: Robot, q: NDArray[np.float64], budget: NDArray[np.float64], *,
                           draws: int,
                           seed: int = 0) -> MonteCarloEstimate:
    """Estimate the pose-error covariance over the motion q (n, dof) from ``draws`` draws."""
    draws = check_count("draws", draws, minimum=2)
    seed = check_count("seed", seed, minimum=0)
    rng = np.random.default_rng(seed)
    table = dh_table(robot)
    nominal = pose_from_dh(q, table)
    n = q.shape[0]
    chunk = max(1, _CONFIGS_PER_CHUNK // n)
    total = np.zeros((n, 6))
    products = np.zeros((n, 6, 6))
    for start in range(0, draws, chunk):
        k = min(chunk, draws - start)
        delta = rng.standard_normal((k, 1) + budget.shape) * budget
        error = pose_deviation(q, table, delta, nominal)
        total += error.sum(axis=0)
        products += np.einsum("kni,knj->nij", error, error, optimize=True)
    mean = total / draws
    covariance = (products - draws * mean[..., :, None] * mean[..., None, :]) / (draws - 1)
    return MonteCarloEstimate(mean, covariance, draws, seed)
