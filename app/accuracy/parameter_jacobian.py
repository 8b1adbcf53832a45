"""The parameter Jacobian: derivative of the end pose w.r.t. every D-H parameter, analytic.

The paper's chain ``dT/dU = T_1 ... (dT_i/dU) ... T_n`` has a closed form: perturbing one
parameter of link i moves everything beyond it by a rigid twist, so ``(dT/dU) T^-1`` is the twist
``[omega; v]`` below, read off the nominal frames (frame i-1 is where link i starts, frame i where
it ends; ``p`` is the hand position):

=========  ================================  ==========
parameter  dp/dU  (v + omega x p, at p)      omega
=========  ================================  ==========
theta_i    z_{i-1} x (p - o_{i-1})           z_{i-1}
d_i        z_{i-1}                           0
a_i        x_i                               0
alpha_i    x_i x (p - o_i)                   x_i
=========  ================================  ==========

(``Rz(theta)`` turns about z_{i-1} through o_{i-1}; ``Tz(d)`` slides along it; ``Tx(a)`` slides
along x_i, which ``Rx(alpha)`` leaves fixed; ``Rx(alpha)`` turns about x_i through o_i.) The
paper set every alpha column to zero; the table shows it is zero only where x_i passes through
the hand (position) and never for the orientation.

The X-Y-Z fixed angles follow by the chain rule through their formulas, with ``dR = [omega]x R``
(:func:`xyz_fixed_rate_matrix`). Both derivatives are singular only where the angles are: at
beta = ±pi/2 (gimbal lock), where alpha and gamma are not separately defined and beta is not
differentiable. Poses within ``GIMBAL_LOCK_COS`` of it (a third of the right-angle postures of
exo7 are exactly there) get NaN angle rows: the angle errors are undefined, not huge.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.kinematics import Robot

GIMBAL_LOCK_COS = 1e-9


def pose_parameter_jacobian(robot: Robot, q: ArrayLike) -> NDArray[np.float64]:
    """q (..., dof) [rad] -> J (..., 6, 4 * dof).

    Rows: position x, y, z [m per unit], X-Y-Z fixed angles alpha, beta, gamma [rad per unit].
    Columns: the parameters in flat kind-major order (theta_1..n, d_1..n, a_1..n, alpha_1..n);
    units per column are rad (theta, alpha) and m (d, a).
    """
    frames = robot.frames(q)
    dof = frames.shape[-3] - 1
    # Column layout (..., 3, dof): component on axis -2, link on axis -1.
    z_prev = np.swapaxes(frames[..., :-1, :3, 2], -1, -2)
    x_link = np.swapaxes(frames[..., 1:, :3, 0], -1, -2)
    p = frames[..., -1, :3, 3, None]
    J = np.zeros(frames.shape[:-3] + (6, 4, dof))
    J[..., :3, 0, :] = _cross(z_prev, p - np.swapaxes(frames[..., :-1, :3, 3], -1, -2))
    J[..., :3, 1, :] = z_prev
    J[..., :3, 2, :] = x_link
    J[..., :3, 3, :] = _cross(x_link, p - np.swapaxes(frames[..., 1:, :3, 3], -1, -2))
    rates = xyz_fixed_rate_matrix(frames[..., -1, :3, :3])
    J[..., 3:, 0, :] = rates @ z_prev
    J[..., 3:, 3, :] = rates @ x_link
    return J.reshape(J.shape[:-2] + (4 * dof,))


def xyz_fixed_rate_matrix(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """E (..., 3, 3) with d[alpha, beta, gamma] = E omega when R (..., 3, 3) turns at omega.

    The chain rule through alpha = atan2(-r23, r33), beta = asin(r13), gamma = atan2(-r12, r11)
    with dR = [omega]x R (so dr_ij = (omega x column j)_i):
    d alpha = (r23 dr33 - r33 dr23) / (r23² + r33²), d beta = dr13 / sqrt(1 - r13²),
    d gamma = (r12 dr11 - r11 dr12) / (r11² + r12²); each is linear in omega, giving E's rows.
    NaN rows where ``gimbal_locked(R)``.
    """
    r11, r12, r13 = R[..., 0, 0], R[..., 0, 1], R[..., 0, 2]
    r21, r22, r23 = R[..., 1, 0], R[..., 1, 1], R[..., 1, 2]
    r31, r32, r33 = R[..., 2, 0], R[..., 2, 1], R[..., 2, 2]
    cos2_alpha_path = r23 * r23 + r33 * r33
    cos2_gamma_path = r11 * r11 + r12 * r12
    cos_beta = np.sqrt(cos2_gamma_path)
    locked = cos_beta < GIMBAL_LOCK_COS
    if np.any(locked):
        cos2_alpha_path = np.where(locked, np.nan, cos2_alpha_path)
        cos2_gamma_path = np.where(locked, np.nan, cos2_gamma_path)
        cos_beta = np.where(locked, np.nan, cos_beta)
    E = np.zeros(R.shape)
    # dr33 = w0 r23 - w1 r13, dr23 = w2 r13 - w0 r33
    E[..., 0, 0] = cos2_alpha_path / cos2_alpha_path   # 1, or NaN at the lock
    E[..., 0, 1] = -r23 * r13 / cos2_alpha_path
    E[..., 0, 2] = -r33 * r13 / cos2_alpha_path
    # dr13 = w1 r33 - w2 r23
    E[..., 1, 1] = r33 / cos_beta
    E[..., 1, 2] = -r23 / cos_beta
    # dr11 = w1 r31 - w2 r21, dr12 = w1 r32 - w2 r22
    E[..., 2, 1] = (r12 * r31 - r11 * r32) / cos2_gamma_path
    E[..., 2, 2] = (r11 * r22 - r12 * r21) / cos2_gamma_path
    return E


def gimbal_locked(R: NDArray[np.float64]) -> NDArray[np.bool_]:
    """R (..., 3, 3) -> bool (...): beta within ``GIMBAL_LOCK_COS`` of ±pi/2 (|cos beta| below)."""
    return np.hypot(R[..., 0, 0], R[..., 0, 1]) < GIMBAL_LOCK_COS


def _cross(u: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cross products of column vectors: u, v (..., 3, k) -> (..., 3, k)."""
    u0, u1, u2 = u[..., 0, :], u[..., 1, :], u[..., 2, :]
    v0, v1, v2 = v[..., 0, :], v[..., 1, :], v[..., 2, :]
    return np.stack([u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0], axis=-2)
