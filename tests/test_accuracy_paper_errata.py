"""The exo7 paper's errata (README, *Static error analysis*), each checked against the
console's analytic parameter Jacobian: the printed dT/dd5 column is the x-axis of frame 4, the
true one is z4; the dgamma formula with its indices corrected is our gamma row; and its Table 2
cannot come from any first-order model of its own equations."""

import numpy as np
import pytest

from app.accuracy import KINDS, paper_study, pose_parameter_jacobian
from app.kinematics import xyz_fixed_from_matrix

# The paper's Table 2 (BRIEF §4): per case (L [mm], A [rad]) the maximum absolute error,
# x, y, z [mm] and alpha, beta, gamma [rad].
PAPER_TABLE_2 = {(0.05, 0.02): (15.97, 9.18, 17.63, 0.019, 0.013, 0.009),
                 (0.10, 0.02): (22.02, 13.84, 18.24, 0.021, 0.014, 0.015),
                 (0.05, 0.04): (33.14, 21.84, 30.69, 0.036, 0.024, 0.018)}
DOF = 7


@pytest.fixture()
def q(rng):
    return rng.uniform(-np.pi, np.pi, size=(50, DOF))


def _column(J, kind, i):
    return J[..., KINDS.index(kind) * DOF + i]


def test_the_d5_column_is_z4_as_the_errata_print_it_not_the_papers_x4(exo7, q):
    c1, c2, c3, c4 = (np.cos(q[:, k]) for k in range(4))
    s1, s2, s3, s4 = (np.sin(q[:, k]) for k in range(4))
    z4 = np.stack([(c1 * c2 * c3 - s1 * s3) * s4 + c1 * s2 * c4,
                   (s1 * c2 * c3 + c1 * s3) * s4 + s1 * s2 * c4,
                   s2 * c3 * s4 - c2 * c4], axis=-1)
    column = _column(pose_parameter_jacobian(exo7, q), "d", 4)[:, :3]
    frames = exo7.frames(q)
    assert np.allclose(column, z4, atol=1e-12)
    assert np.allclose(column, frames[:, 4, :3, 2], atol=1e-12)
    assert np.all(np.linalg.norm(column - frames[:, 4, :3, 0], axis=-1) > 1e-6)   # not x4


def test_the_corrected_dgamma_formula_is_our_gamma_row(exo7, q):
    # R = Rx(alpha) Ry(beta) Rz(gamma): row 2 of Rx(alpha)^T R is (sin gamma, cos gamma, 0), so
    # gamma = atan2(t21 ca + t31 sa, t22 ca + t32 sa) and its derivative has the first factor
    # (t22 ca + t32 sa) and the first denominator term (t21 ca + t31 sa)^2.
    J = pose_parameter_jacobian(exo7, q)
    frames = exo7.frames(q)
    R = frames[:, -1, :3, :3]
    alpha = xyz_fixed_from_matrix(R)[:, 0]
    ca, sa = np.cos(alpha), np.sin(alpha)
    for i in range(DOF):
        column = _column(J, "theta", i)
        omega = frames[:, i, :3, 2]                                   # z_{i-1}
        dR = np.cross(omega[:, :, None], R, axis=1)                  # [omega]x R
        dalpha = column[:, 3]

        def turned(t, k):                     # t2k ca + t3k sa, and its derivative
            value = t[:, 1, k] * ca + t[:, 2, k] * sa
            rate = (dR[:, 1, k] * ca + dR[:, 2, k] * sa
                    + (t[:, 2, k] * ca - t[:, 1, k] * sa) * dalpha)
            return value, rate

        (S, dS), (C, dC) = turned(R, 0), turned(R, 1)
        dgamma = (C * dS - S * dC) / (S ** 2 + C ** 2)
        assert np.allclose(dgamma, column[:, 5], atol=1e-9), i


def test_the_papers_table_2_is_no_first_order_model_of_its_equations(exo7, q):
    J = pose_parameter_jacobian(exo7, q)
    lengths = np.concatenate([J[..., KINDS.index(k) * DOF:(KINDS.index(k) + 1) * DOF]
                              for k in ("d", "a")], axis=-1)         # (50, 6, 14)
    # Lengths never turn the hand: orientation cannot change when only L changes ...
    assert np.all(lengths[:, 3:] == 0.0)
    # ... and each moves it along a unit vector: +0.05 mm on all 14 moves a coordinate <= 0.7 mm.
    assert np.allclose(np.linalg.norm(lengths[:, :3], axis=1), 1.0)
    bound_mm = lengths.shape[-1] * 0.05
    ours = paper_study(samples=401).table()                 # (case, mode, 6) [m, rad]
    assert np.all(np.abs(ours[1, :, :3] - ours[0, :, :3]) * 1e3 <= bound_mm)
    assert np.allclose(ours[1, :, 3:], ours[0, :, 3:], rtol=0, atol=1e-12)
    paper = np.array([PAPER_TABLE_2[(0.05, 0.02)], PAPER_TABLE_2[(0.10, 0.02)]])
    moved = np.abs(paper[1] - paper[0])
    assert moved[0] > bound_mm              # x moves 6.05 mm: beyond any first-order reading
    assert np.all(moved[3:] > 0)            # and the orientation moved with L alone
