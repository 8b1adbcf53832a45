"""X-Y-Z fixed angles, the console's orientation triple: R = Rx(alpha) Ry(beta) Rz(gamma)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def xyz_fixed_from_matrix(R: ArrayLike) -> NDArray[np.float64]:
    """R (..., 3, 3) -> [alpha, beta, gamma] (..., 3) [rad], beta in [-pi/2, pi/2].

    alpha = atan2(-r23, r33), beta = asin(r13), gamma = atan2(-r12, r11) (BRIEF §4); beta is taken
    as atan2(r13, hypot(r11, r12)) so it stays accurate near ±pi/2.
    """
    M = np.asarray(R, dtype=float)
    alpha = np.arctan2(-M[..., 1, 2], M[..., 2, 2])
    beta = np.arctan2(M[..., 0, 2], np.hypot(M[..., 0, 0], M[..., 0, 1]))
    gamma = np.arctan2(-M[..., 0, 1], M[..., 0, 0])
    return np.stack([alpha, beta, gamma], axis=-1)


def matrix_from_xyz_fixed(angles: ArrayLike) -> NDArray[np.float64]:
    """[alpha, beta, gamma] (..., 3) [rad] -> R = Rx(alpha) Ry(beta) Rz(gamma) (..., 3, 3)."""
    abc = np.asarray(angles, dtype=float)
    ca, cb, cg = np.cos(abc[..., 0]), np.cos(abc[..., 1]), np.cos(abc[..., 2])
    sa, sb, sg = np.sin(abc[..., 0]), np.sin(abc[..., 1]), np.sin(abc[..., 2])
    R = np.empty(abc.shape[:-1] + (3, 3))
    R[..., 0, 0] = cb * cg
    R[..., 0, 1] = -cb * sg
    R[..., 0, 2] = sb
    R[..., 1, 0] = ca * sg + sa * sb * cg
    R[..., 1, 1] = ca * cg - sa * sb * sg
    R[..., 1, 2] = -sa * cb
    R[..., 2, 0] = sa * sg - ca * sb * cg
    R[..., 2, 1] = sa * cg + ca * sb * sg
    R[..., 2, 2] = ca * cb
    return R


def pose_from_position_xyz_fixed(position_m: ArrayLike,
                                 angles_rad: ArrayLike) -> NDArray[np.float64]:
    """Homogeneous T (..., 4, 4) from a position (..., 3) [m] and X-Y-Z fixed angles (..., 3)."""
    p = np.asarray(position_m, dtype=float)
    R = matrix_from_xyz_fixed(angles_rad)
    T = np.zeros(np.broadcast_shapes(p.shape, R.shape[:-1]) [:-1] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = p
    T[..., 3, 3] = 1.0
    return T
