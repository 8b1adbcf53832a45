"""The error modes over a sampled motion: how the parameter errors combine into a pose error.

============  ===================================================================================
``paper``     the signed first-order sum ``J delta`` with every delta positive (the paper's
              eqs. (1)-(2), with the alpha terms it dropped restored)
``worst``     the sum of absolute first-order terms ``|J| delta``: a guaranteed bound on the linear
              error for any signs of the deltas
``rss``       the standard deviation of the linear error when the deltas are independent with the
              budget as standard deviations: sqrt of the diagonal of ``J Sigma J^T`` (1 sigma)
``exact``     perturbed forward kinematics with every delta positive, minus nominal, angle
              differences wrapped to (-pi, pi]: shows where the linear model holds
============  ===================================================================================
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from app.accuracy.perturbed_fk import dh_table, pose_deviation
from app.exceptions import InvalidInput
from app.kinematics import Robot

MODES = ("paper", "worst", "rss", "exact")


def check_mode(mode: object) -> str:
    if mode not in MODES:
        raise InvalidInput("mode", mode, "one of " + ", ".join(MODES))
    return mode


def pose_error(robot: Robot, q: NDArray[np.float64], budget: NDArray[np.float64], mode: str, *,
               J: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """Pose error (n, 6) over the motion q (n, dof): [m] x, y, z then [rad] alpha, beta, gamma.

    budget (4, dof) as :func:`app.accuracy.parameters.budget_from`; ``J`` (n, 6, 4 dof), the
    parameter Jacobian of q, serves the linear modes (computed by the caller once per motion).
    """
    check_mode(mode)
    if mode == "exact":
        return pose_deviation(q, dh_table(robot), budget)
    if J is None:
        raise InvalidInput("J", None, f"the parameter Jacobian of q for mode {mode!r}")
    delta = budget.reshape(-1)
    if mode == "paper":
        return J @ delta
    if mode == "worst":
        return np.abs(J) @ delta
    return np.sqrt((J * J) @ (delta * delta))


def pose_covariance(J: NDArray[np.float64], budget: NDArray[np.float64]) -> NDArray[np.float64]:
    """First-order pose covariance ``J Sigma J^T`` (n, 6, 6) for independent parameter errors
    with standard deviations ``budget`` (4, dof); units m² / m·rad / rad² as the rows of J."""
    variance = budget.reshape(-1) ** 2
    covariance: NDArray[np.float64] = np.einsum("nik,k,njk->nij", J, variance, J, optimize=True)
    return covariance
