"""The exo7 paper's error study as a built-in: three budgets over the paper's motion law."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from app.accuracy.analysis import ErrorAnalysis, analyse_errors
from app.accuracy.modes import MODES
from app.accuracy.motion import DEFAULT_SAMPLES, paper_motion
from app.accuracy.parameter_jacobian import pose_parameter_jacobian
from app.accuracy.parameters import budget_from
from app.kinematics import Robot, load_robot


class StudyCase(NamedTuple):
    """A uniform budget: ``length_error_m`` on every d and a, ``angle_error_rad`` on every
    theta and alpha."""

    length_error_m: float
    angle_error_rad: float


PAPER_CASES = (StudyCase(0.05e-3, 0.02), StudyCase(0.10e-3, 0.02), StudyCase(0.05e-3, 0.04))


class Study(NamedTuple):
    """The study's cases and one :class:`ErrorAnalysis` per case, over the same motion."""

    cases: tuple[StudyCase, ...]
    analyses: tuple[ErrorAnalysis, ...]
    modes: tuple[str, ...]

    def table(self) -> NDArray[np.float64]:
        """Maximum absolute errors (cases, modes, 6): [m] x, y, z then [rad] alpha, beta, gamma."""
        return np.array([[analysis.max_abs(mode) for mode in self.modes]
                         for analysis in self.analyses])


def paper_study(*, robot: Robot | None = None, samples: int = DEFAULT_SAMPLES,
                cases: tuple[StudyCase, ...] = PAPER_CASES,
                modes: tuple[str, ...] = MODES) -> Study:
    """Run the paper's cases on ``robot`` (default exo7) over the paper's law.

    The motion's parameter Jacobian does not depend on the budget: it is computed once.
    """
    robot = load_robot("exo7") if robot is None else robot
    J = pose_parameter_jacobian(robot, paper_motion(samples, dof=robot.dof)[1])
    analyses = tuple(
        analyse_errors(robot, budget_from(robot.dof, length_error_m=case.length_error_m,
                                          angle_error_rad=case.angle_error_rad),
                       samples=samples, modes=modes, J=J)
        for case in cases)
    return Study(tuple(cases), analyses, tuple(modes))
