"""Forward kinematics with every D-H parameter free: the reference the linear modes are judged by.

``app.kinematics.chain.walk`` is the console's FK, fast because the link constants are fixed
Python floats. Here the table itself varies (one perturbed table per Monte-Carlo draw), so every
parameter is an array broadcast over the batch.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from app.accuracy.parameter_jacobian import gimbal_locked
from app.kinematics import Robot, xyz_fixed_from_matrix


def dh_table(robot: Robot) -> NDArray[np.float64]:
    """The nominal table ``(4, dof)``: rows theta offset (0: q is the D-H theta), d [m], a [m],
    alpha [rad], in ``KINDS`` order."""
    links = robot.model.links
    return np.array([[0.0] * len(links), [link.d for link in links], [link.a for link in links],
                     [link.alpha for link in links]])


def pose_from_dh(q: NDArray[np.float64], table: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """End pose of the chain ``T_i = Rz(q_i + theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``.

    q (..., dof) [rad]; table (..., 4, dof) as :func:`dh_table` (broadcast against q).
    Returns position (..., 3) [m] and rotation R (..., 3, 3), both in the base frame.
    """
    q = np.asarray(q, dtype=float)
    table = np.asarray(table, dtype=float)
    theta = q + table[..., 0, :]
    batch = np.broadcast_shapes(theta.shape[:-1], table.shape[:-2])
    # Joint-first views: item i is link i's value over the batch.
    c, s = np.moveaxis(np.cos(theta), -1, 0), np.moveaxis(np.sin(theta), -1, 0)
    d, a = np.moveaxis(table[..., 1, :], -1, 0), np.moveaxis(table[..., 2, :], -1, 0)
    ca = np.moveaxis(np.cos(table[..., 3, :]), -1, 0)
    sa = np.moveaxis(np.sin(table[..., 3, :]), -1, 0)
    # Columns x, y, z of the rotation and the origin p, each three component arrays.
    x, y, z, p = [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]
    for i in range(theta.shape[-1]):
        p = [p[k] + d[i] * z[k] for k in range(3)]
        x, y = ([c[i] * x[k] + s[i] * y[k] for k in range(3)],
                [c[i] * y[k] - s[i] * x[k] for k in range(3)])
        p = [p[k] + a[i] * x[k] for k in range(3)]
        y, z = ([ca[i] * y[k] + sa[i] * z[k] for k in range(3)],
                [ca[i] * z[k] - sa[i] * y[k] for k in range(3)])
    position = np.stack([np.broadcast_to(v, batch) for v in p], axis=-1)
    R = np.stack([np.stack([np.broadcast_to(v, batch) for v in column], axis=-1)
                  for column in (x, y, z)], axis=-1)
    return position, R


def wrap_angle(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Angles [rad] wrapped to (-pi, pi]."""
    wrapped: NDArray[np.float64] = np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)
    return wrapped


def pose_deviation(q: NDArray[np.float64], table: NDArray[np.float64], delta: NDArray[np.float64],
                   nominal: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
                   ) -> NDArray[np.float64]:
    """Exact pose error of the table perturbed by ``delta`` (..., 4, dof), against ``table``.

    Returns (..., 6): position error [m], then the X-Y-Z fixed angle errors [rad], each angle
    difference wrapped to (-pi, pi] so that no error jumps by 2 pi where an angle wraps; NaN
    where the nominal pose is gimbal-locked (the angle errors are undefined there).
    ``nominal`` is :func:`pose_from_dh` of (q, table), if the caller has it already.
    """
    p0, R0 = pose_from_dh(q, table) if nominal is None else nominal
    p1, R1 = pose_from_dh(q, table + delta)
    out = np.empty(np.broadcast_shapes(p0.shape, p1.shape)[:-1] + (6,))
    out[..., :3] = p1 - p0
    out[..., 3:] = wrap_angle(xyz_fixed_from_matrix(R1) - xyz_fixed_from_matrix(R0))
    out[..., 3:] = np.where(gimbal_locked(R0)[..., None], np.nan, out[..., 3:])
    return out
