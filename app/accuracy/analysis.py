"""One error analysis: a robot, a motion, a budget -> the pose error per mode and the ranking."""

from __future__ import annotations

from dataclasses import dataclass
from collections.abc import Mapping

import numpy as np

from app.accuracy.modes import MODES, check_mode, pose_covariance, pose_error
from app.accuracy.motion import DEFAULT_SAMPLES, motion_array, paper_motion
from app.accuracy.parameter_jacobian import pose_parameter_jacobian
from app.accuracy.parameters import Parameter, budget_from, parameters_of
from app.accuracy.sensitivity import Sensitivity, sensitivity_from_jacobian
from app.exceptions import InvalidInput
from app.kinematics import Robot

POSE_AXES = ("x", "y", "z", "alpha", "beta", "gamma")


@dataclass(frozen=True)
class ErrorAnalysis:
    """The result over n samples of a motion.

    t (n,): the paper law's cycle angle [rad], or the caller's sample times; q (n, dof) [rad];
    budget (4, dof) [rad, m]; errors: mode -> (n, 6) series ([m] x, y, z, [rad] alpha, beta,
    gamma; for ``rss`` the 1-sigma curve); parameters: the 4 * dof columns, kind-major;
    jacobian (n, 6, 4 dof): the parameter Jacobian of q; custom_motion: q came from the caller.
    """

    robot_id: str
    t: np.ndarray
    q: np.ndarray
    budget: np.ndarray
    errors: Mapping[str, np.ndarray]
    sensitivity: Sensitivity
    parameters: tuple[Parameter, ...]
    jacobian: np.ndarray
    custom_motion: bool

    def max_abs(self, mode: str) -> np.ndarray:
        """Maximum absolute error over the motion (6,), [m] then [rad]; the angle maxima leave
        out gimbal-locked samples (NaN if every sample is locked)."""
        return largest_abs(self.errors[check_mode(mode)])

    @property
    def gimbal_locked(self) -> np.ndarray:
        """bool (n,): samples at beta = ±pi/2, where the angle errors are undefined."""
        return np.isnan(self.jacobian[:, 3, 0])

    def rss_std(self) -> np.ndarray:
        """The ``rss`` curve (n, 6), from the stored Jacobian whichever modes were run."""
        return np.sqrt(np.diagonal(pose_covariance(self.jacobian, self.budget), axis1=-2,
                                   axis2=-1))


def analyse_errors(robot: Robot, budget: np.ndarray | Mapping[str, object], *, q=None, t=None,
                   samples: int = DEFAULT_SAMPLES, modes: tuple[str, ...] = MODES,
                   J: np.ndarray | None = None) -> ErrorAnalysis:
    """Pose errors of ``robot`` with ``budget`` over a motion, in each of ``modes``.

    ``budget``: (4, dof) magnitudes [rad, m] in ``KINDS`` order, or a mapping from kind to a
    scalar or (dof,) (kinds left out: no error), as :func:`app.accuracy.parameters.budget_from`.

    The motion is q (n, dof) [rad] (a recorded session, a prescribed exercise) with optional
    sample times t (n,) [s], or by default the paper's law over t in [0, 2 pi] with ``samples``
    samples. ``J`` is the motion's parameter Jacobian, when the caller reuses it across budgets.
    """
    custom = q is not None
    if not custom:
        t, q = paper_motion(samples, dof=robot.dof)
    else:
        q = motion_array(q, robot.dof)
        t = np.arange(q.shape[0], dtype=float) if t is None else _times(t, q.shape[0])
    budget = budget_from(robot.dof, per_parameter=budget)
    if J is None:
        J = pose_parameter_jacobian(robot, q)
    elif J.shape != (q.shape[0], 6, 4 * robot.dof):
        raise InvalidInput("J", f"shape {J.shape}", f"({q.shape[0]}, 6, {4 * robot.dof}): "
                                                   "the parameter Jacobian of this motion")
    errors = {mode: pose_error(robot, q, budget, check_mode(mode), J=J) for mode in modes}
    return ErrorAnalysis(robot_id=robot.id, t=t, q=q, budget=budget, errors=errors,
                         sensitivity=sensitivity_from_jacobian(J, budget),
                         parameters=parameters_of(robot.joint_names), jacobian=J,
                         custom_motion=custom)


def largest_abs(values: np.ndarray) -> np.ndarray:
    """Largest |value| over the first axis, NaN (undefined) samples left out; NaN if all are."""
    magnitude = np.abs(values)
    largest = np.where(np.isnan(magnitude), -np.inf, magnitude).max(axis=0)
    return np.where(np.isneginf(largest), np.nan, largest)


def _times(t, n: int) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if t.shape != (n,) or not np.all(np.isfinite(t)):
        raise InvalidInput("t", f"shape {t.shape}", f"({n},) finite sample times, one per q row")
    return t
