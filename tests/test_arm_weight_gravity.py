"""The supervisor's arm weight is computed by a gravity-only pass of the arm's compiled RNE
(issue 16): the very numbers of the full RNE with the arm held still, NaN in, NaN out."""

import numpy as np
import pytest

from app.kinematics import load_robot
from app.twin import ArmWeight
from app.twin.arm_rne import gravity_rows, rne_rows


@pytest.mark.parametrize("robot_name, body_mass_kg", [("exo6", 75.0), ("exo7", 150.0)])
def test_the_arm_weight_is_the_full_rne_of_the_arm_held_still_bit_for_bit(robot_name,
                                                                         body_mass_kg):
    weight = ArmWeight(load_robot(robot_name), body_mass_kg=body_mass_kg)
    rng = np.random.default_rng(5)
    q = rng.uniform(-3.2, 3.2, (500, weight.dof))
    still, full = np.zeros_like(q), np.empty_like(q)
    rne_rows(weight._chain, q, still, still, full)
    assert np.array_equal(weight(q), full)
    assert np.abs(full).max() > 1.0                      # a real load, not zeros
    one = np.empty((1, weight.dof))
    gravity_rows(weight._chain, q[3:4].copy(), one)      # one row alone: the same numbers
    assert np.array_equal(one[0], full[3])
    bad = q[:2].copy()
    bad[1, 1] = np.nan
    out = weight(bad)
    assert np.all(np.isfinite(out[0])) and np.isnan(out[1]).any()
