"""Which parameters matter: each parameter's share of the pose error over a motion.

Parameter k moves the pose by ``c_k(t) = J_k(t) delta_k`` to first order. Two views of it:

- ``position_share`` / ``orientation_share``: k's part of the mean-square ``rss`` error over the
  whole motion, ``sum_t |c_k|^2 / sum_t sum_j |c_j|^2`` (position rows, or the three angle rows);
  each sums to 1 over the parameters and ranks them.
- ``peak_position_share`` / ``peak_orientation_share``: k's signed part of the ``paper``-mode error
  at the sample where that error is largest (its projection on the error), also summing to 1.

``max_position_m`` / ``max_orientation_rad`` are the largest ``|c_k|`` over the motion.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray


class Sensitivity(NamedTuple):
    """Per parameter, flat kind-major order (4 * dof,), as described in the module docstring."""

    max_position_m: NDArray[np.float64]
    max_orientation_rad: NDArray[np.float64]
    position_share: NDArray[np.float64]
    orientation_share: NDArray[np.float64]
    peak_position_share: NDArray[np.float64]
    peak_orientation_share: NDArray[np.float64]

    def ranking(self, *, by: str = "position_share") -> NDArray[np.intp]:
        """Flat parameter indices, the largest share first (stable for ties)."""
        return np.argsort(-getattr(self, by), kind="stable")


def sensitivity_from_jacobian(J: NDArray[np.float64], budget: NDArray[np.float64]) -> Sensitivity:
    """J (n, 6, 4 dof) of a motion and budget (4, dof) -> :class:`Sensitivity`."""
    contribution = J * budget.reshape(-1)
    # Gimbal-locked samples (NaN angle rows) have no angle error to share: left out.
    position = contribution[:, :3, :]
    orientation = np.nan_to_num(contribution[:, 3:, :], nan=0.0)
    return Sensitivity(
        max_position_m=np.sqrt(np.einsum("nik,nik->nk", position, position).max(axis=0)),
        max_orientation_rad=np.sqrt(np.einsum("nik,nik->nk", orientation, orientation)
                                    .max(axis=0)),
        position_share=_variance_share(position),
        orientation_share=_variance_share(orientation),
        peak_position_share=_peak_share(position),
        peak_orientation_share=_peak_share(orientation))


def _variance_share(part: NDArray[np.float64]) -> NDArray[np.float64]:
    per_parameter: NDArray[np.float64] = np.einsum("nik,nik->k", part, part)
    total = per_parameter.sum()
    return per_parameter / total if total > 0 else np.zeros_like(per_parameter)


def _peak_share(part: NDArray[np.float64]) -> NDArray[np.float64]:
    error = part.sum(axis=2)
    norm2 = np.einsum("ni,ni->n", error, error)
    peak = int(np.argmax(norm2))
    if norm2[peak] == 0:
        return np.zeros(part.shape[2])
    shares: NDArray[np.float64] = error[peak] @ part[peak] / norm2[peak]
    return shares
