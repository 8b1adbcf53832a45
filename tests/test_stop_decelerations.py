"""The stop decelerations are the device's (the robot model file), not the patient's comfort
cap; the braking motion never reverses a joint and never leaves the range."""


import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.exceptions import InvalidInput
from app.kinematics import load_robot
from app.safety import SafetyLimits, decelerate_to_hold, limits_for
from app.trajectory import RomProfile


@pytest.mark.parametrize("robot_id", ["exo6", "exo7"])
@pytest.mark.parametrize("comfort_deg_s2", [40.0, 1.0])
def test_the_limits_brake_at_the_model_files_decelerations_whatever_the_comfort_cap(
        robot_id, comfort_deg_s2):
    robot = load_robot(robot_id)
    rom = RomProfile.for_robot(robot, max_acceleration_deg_s2=comfort_deg_s2)
    limits = limits_for(robot, rom, interaction_max_nm=5.0)
    model = robot.model
    assert np.degrees(limits.stop_decel) == pytest.approx([j.stop_decel_deg_s2
                                                           for j in model.joints])
    assert np.degrees(limits.emergency_decel) == pytest.approx([j.emergency_decel_deg_s2
                                                                for j in model.joints])
    assert limits.emergency_category == model.stops.emergency_category == 1
    assert np.all(limits.stop_decel > 5 * limits.qdd_max)
    assert "0.15 s" in model.stops.source                    # the file says why


def _limits(**kw):
    base = dict(q_lo=[-1.0, -1.0], q_hi=[1.0, 1.0], qd_max=[0.5, 0.5], qdd_max=[0.02, 0.02],
                interaction_max=[5.0, 5.0])
    return SafetyLimits(**{**base, **kw})


def test_safety_limits_default_to_a_device_stop_not_the_comfort_cap():
    limits = _limits()
    assert np.degrees(limits.stop_decel) == pytest.approx([240.0, 240.0])
    assert np.degrees(limits.emergency_decel) == pytest.approx([360.0, 360.0])
    assert limits.interaction_emergency == pytest.approx([10.0, 10.0])
    assert limits.braking_margin == pytest.approx(2 * limits.margin)


@pytest.mark.parametrize("kw,field", [
    ({"stop_decel": [4.0, 7.0], "emergency_decel": [6.0, 6.0]}, "emergency_decel"),
    ({"stop_decel": [4.0, float("nan")]}, "stop_decel"),
    ({"emergency_decel": -1.0}, "emergency_decel"),
    ({"emergency_category": 2}, "emergency_category"),
    ({"interaction_emergency": [4.0, 4.0]}, "interaction_emergency"),
    ({"braking_margin": 0.001}, "braking_margin"),
])
def test_bad_stop_limits_are_refused_naming_the_field(kw, field):
    with pytest.raises(InvalidInput, match=field):
        _limits(**kw)


@settings(max_examples=300, deadline=None)
@given(q0=st.lists(st.floats(-1.2, 1.2), min_size=3, max_size=3),
       qd0=st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
       decel=st.floats(0.5, 20.0), ceiling=st.floats(1.0, 2.0))
def test_a_braking_motion_is_monotone_per_joint_and_stays_in_range(q0, qd0, decel, ceiling):
    lo, hi = np.full(3, -1.0), np.full(3, 1.0)
    stop = decelerate_to_hold(np.array(q0), np.array(qd0), q_lo=lo, q_hi=hi,
                              decel=np.full(3, decel), emergency_decel=np.full(3, decel * ceiling),
                              period_s=0.001)
    q = np.vstack([np.clip(q0, lo, hi), stop.q])
    steps = np.diff(q, axis=0) * np.sign(qd0)
    assert np.all(steps >= -1e-12)                        # never against the motion
    assert np.all((stop.q >= lo) & (stop.q <= hi))
    assert np.all(stop.qd[-1] == 0.0)
    assert np.all(stop.qd * np.sign(qd0) >= 0)            # velocity never reverses
