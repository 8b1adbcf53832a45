"""The humerus twist: the upper arm's axial rotation relative to the anatomical neutral.

**Definition.** Let R(q) be the humerus frame in the base frame (frame 3 of the chain: it moves
with joint 3, shoulder rotation, and nothing after it) and R_n the same frame at the anatomical
neutral (every anatomical angle 0: arm hanging, elbow straight). The humerus's rotation from
neutral, R(q)·R_nᵀ, splits uniquely into a twist about the neutral long axis followed by a swing
(the swing-twist decomposition); the humerus twist is the angle of that twist, about the axis
from the elbow to the shoulder centre, positive for internal rotation of a right arm (mirrored
for a left arm). A swing alone (any plane and elevation reached by the shortest turn from
hanging) is no twist.

**Why a coupled limit.** Both shoulders are plane-of-elevation gimbals: joint 1 turns about the
vertical axis, which is the neutral long axis of the humerus, and joint 3 about the humerus
itself. For such a chain the swing-twist of R(q)·R_nᵀ is exactly
``twist = s1 (q1 - q1_n) + s3 (q3 - q3_n)`` (s1, s3 = ±1, the directions of the two axes along
the humerus), at every elevation: for a right arm, the anatomical rotation minus the plane of
elevation. So per-joint limits on joints 1 and 3 allow twists far beyond anatomy (a plane of
elevation of 120° with neutral rotation is 120° of external twist). The closed form is also
continuous where the swing is 180° (arm overhead), where the decomposition itself is singular;
it is what the supervisor and the planner evaluate (:class:`HumerusTwist`), and the tests check
it against the decomposition computed from the FK frames.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.exceptions import ModelFileError

if TYPE_CHECKING:                       # robot.py imports this module to build its twist
    from app.kinematics.robot import Robot

_PLANE, _ROTATION = 0, 2          # joint indices: plane of elevation, humerus rotation
_PARALLEL_TOL = 1e-9


class HumerusTwist:
    """``twist(q)``: q (..., dof) [rad] -> the humerus twist (...) [rad], internal positive."""

    def __init__(self, robot: Robot):
        neutral = robot.q_from_anatomical(np.zeros(robot.dof))
        frames = robot.frames(neutral)
        axis = frames[1, :3, 3] - frames[3, :3, 3]        # elbow -> shoulder centre, neutral
        axis /= np.linalg.norm(axis)
        s1 = float(frames[0, :3, 2] @ axis)               # joint 1 turns about z0
        s3 = float(frames[2, :3, 2] @ axis)               # joint 3 turns about z2
        if abs(abs(s1) - 1) > _PARALLEL_TOL or abs(abs(s3) - 1) > _PARALLEL_TOL:
            raise ModelFileError(robot.model.source, "joints",
                                 "the humerus twist needs a plane-of-elevation shoulder: joint 1 "
                                 "about the hanging humerus, joint 3 about the humerus")
        mirror = 1.0 if robot.model.side == "right" else -1.0
        self._s1, self._s3 = mirror * round(s1), mirror * round(s3)
        self._bias = -(self._s1 * float(neutral[_PLANE]) + self._s3 * float(neutral[_ROTATION]))
        self._weights = np.zeros(robot.dof)          # the closed form as one dot product
        self._weights[[_PLANE, _ROTATION]] = self._s1, self._s3

    def __call__(self, q: ArrayLike) -> NDArray[np.float64]:
        twist: NDArray[np.float64] = np.asarray(q, dtype=float) @ self._weights + self._bias
        return twist

    @property
    def linear_form(self) -> tuple[NDArray[np.float64], float]:
        """(weights (dof,), bias): ``twist(q) = q @ weights + bias``, exactly (the closed form
        is linear in q, so a quintic in q has a quintic twist: its exact extremes bound it)."""
        return self._weights.copy(), float(self._bias)

    def scalar(self, q: NDArray[np.float64]) -> float:
        """The twist of one configuration q (dof,), as a Python float."""
        return self._s1 * float(q[_PLANE]) + self._s3 * float(q[_ROTATION]) + self._bias


def swing_twist_angle(R_base_humerus: NDArray[np.float64], R_base_neutral: NDArray[np.float64],
                      axis: NDArray[np.float64]) -> NDArray[np.float64]:
    """The twist angle (...) [rad] of the rotation R·R_nᵀ about unit ``axis`` (3,), from the
    rotation matrices (..., 3, 3) directly: 2·atan2(v·axis, w) of its quaternion (w, v), in
    (-π, π]. Singular where the swing is π. The reference the closed form is tested against."""
    Rw = R_base_humerus @ np.swapaxes(R_base_neutral, -1, -2)
    trace = np.trace(Rw, axis1=-2, axis2=-1)
    two_w_squared = 0.5 * (1.0 + trace)                   # 2 w²  (w >= 0)
    sin_axis = 0.5 * np.stack([Rw[..., 2, 1] - Rw[..., 1, 2], Rw[..., 0, 2] - Rw[..., 2, 0],
                               Rw[..., 1, 0] - Rw[..., 0, 1]], axis=-1)   # 2 w v
    angle: NDArray[np.float64] = 2.0 * np.arctan2(sin_axis @ axis, two_w_squared)
    return angle
