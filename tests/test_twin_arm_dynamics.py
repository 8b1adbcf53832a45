"""The arm's inverse dynamics (RNE minus passive torque) is MuJoCo's own mj_inverse."""

import mujoco
import numpy as np
import pytest

from app.kinematics import load_robot
from app.twin import ArmDynamics, ArmWeight


@pytest.mark.parametrize("robot_name", ["exo6", "exo7"])
@pytest.mark.parametrize("patient", ["relaxed", "spastic"])
def test_arm_inverse_dynamics_equals_mujoco_mj_inverse(robot_name, patient):
    arm = ArmDynamics(load_robot(robot_name), patient=patient, body_mass_kg=82.0)
    rng = np.random.default_rng(7)
    for _ in range(50):
        q, qd, qdd = rng.uniform(-3, 3, (3, arm.dof)) * [[1], [2], [20]]
        ours = arm.inverse(q, qd, qdd)
        arm.data.qpos[:], arm.data.qvel[:], arm.data.qacc[:] = q, qd, qdd
        mujoco.mj_inverse(arm.model, arm.data)
        assert ours == pytest.approx(arm.data.qfrc_inverse, abs=1e-12, rel=1e-12)


def test_arm_torque_names_a_bad_input():
    arm = ArmDynamics(load_robot("exo6"))
    with pytest.raises(Exception, match="qd"):
        arm.torque(np.zeros(6), qd=[0.0, np.nan, 0, 0, 0, 0])


@pytest.mark.parametrize("robot_name", ["exo6", "exo7"])
def test_the_arm_weight_is_the_held_still_arm_without_its_tone(robot_name):
    robot = load_robot(robot_name)
    weight = ArmWeight(robot, body_mass_kg=120.0)
    arm = ArmDynamics(robot, body_mass_kg=120.0)
    q = np.random.default_rng(5).uniform(-3, 3, (40, robot.dof))
    zero = np.zeros(robot.dof)
    expected = np.array([arm.inverse(x, zero, zero) + arm.passive(x, zero) for x in q])
    assert weight(q) == pytest.approx(expected, abs=1e-12, rel=1e-12)
    assert np.abs(weight(q)).max() > 10.0          # a 120 kg arm weighs on the shoulder
    light = ArmWeight(robot, body_mass_kg=60.0)(q)
    assert light == pytest.approx(weight(q) / 2, rel=1e-6, abs=1e-6)   # masses scale with body
