"""Compiled passes of the arm's dynamics (issue 16): the supervisor's arm weight by a
gravity-only RNE, the very numbers of the full RNE with the arm held still, NaN in, NaN out;
the interaction sensor's passive tone subtracted in one pass, numpy's numbers."""

import numpy as np
import pytest

from app.kinematics import load_robot
from app.twin import ArmWeight
from app.twin.arm import ArmDynamics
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


@pytest.mark.parametrize("robot_name, patient", [("exo6", "relaxed"), ("exo7", "stiff")])
def test_the_passive_tone_is_subtracted_in_one_pass_with_numpys_numbers(robot_name, patient):
    arm = ArmDynamics(load_robot(robot_name), patient=patient)
    rng = np.random.default_rng(2)
    q, qd = rng.uniform(-2, 2, (300, arm.dof)), rng.uniform(-3, 3, (300, arm.dof))
    tone = -arm._stiffness * (q - arm._spring_q) - arm._damping * qd
    assert np.abs(tone).max() > 0.1
    assert np.array_equal(arm.passive(q, qd), tone)
    assert np.array_equal(arm.passive(q[5], qd[5]), tone[5])
    sensed = rng.normal(size=q.shape)
    expected = sensed - tone
    arm.subtract_passive(q, qd, sensed)
    assert np.array_equal(sensed, expected)
    with pytest.raises(ValueError, match="C-contiguous"):
        arm.subtract_passive(q, qd, np.asfortranarray(sensed))
