"""The check by segment extremes (the session start's) gives the answer of the check of every
1 kHz sample: accepted, or the same first violation (field, quantity, value, allowed, time), for
plans re-checked against narrower ROM versions, lower caps and a narrower humerus twist."""

import numpy as np
import pytest

from app.exceptions import LimitViolation
from app.kinematics import load_robot
from app.trajectory import PiecewiseQuintic, RomProfile, plan_exercise, validate

EXO6, EXO7 = load_robot("exo6"), load_robot("exo7")

CASES = [  # (robot, exercise, plan options, the ROM it is re-checked against)
    (EXO6, "elbow_lift", {"repetitions": 3}, {}),
    (EXO6, "elbow_lift", {"repetitions": 3}, {"joints_deg": {"elbow_flexion": (40, 100)}}),
    (EXO6, "elbow_lift", {"repetitions": 3}, {"joints_deg": {"shoulder_flexion": (0, 80)}}),
    (EXO6, "elbow_lift", {"repetitions": 2}, {"max_velocity_deg_s": 8}),
    (EXO6, "elbow_lift", {"repetitions": 2}, {"max_acceleration_deg_s2": 2}),
    (EXO6, "touch_abdomen_back", {}, {}),
    (EXO6, "touch_abdomen_back", {}, {"joints_deg": {"shoulder_rotation": (0, 30)}}),
    (EXO7, "touch_abdomen_back", {}, {"humerus_twist_deg": (-40, 60)}),
    (EXO7, "touch_abdomen_back", {}, {"humerus_twist_deg": (-90, 5)}),
    (EXO7, "elbow_flexion", {"repetitions": 4}, {"joints_deg": {"elbow_flexion": (10, 140)}}),
]


def _outcome(trajectory, robot, rom, by_extremes):
    try:
        validated = validate(trajectory, robot, rom, by_extremes=by_extremes)
    except LimitViolation as refusal:
        return ("refused", type(refusal).__name__, str(refusal), refusal.field,
                refusal.quantity, refusal.value, refusal.allowed, refusal.t_s)
    return ("accepted", validated)


@pytest.mark.parametrize("robot, exercise, options, narrower", CASES,
                         ids=[f"{r.id}-{e}-{sorted(n)}" for r, e, _, n in CASES])
def test_the_check_by_extremes_answers_as_the_check_of_every_sample(robot, exercise, options,
                                                                    narrower):
    trajectory = plan_exercise(robot, exercise, rom=RomProfile.for_robot(robot),
                               **options).trajectory
    rom = RomProfile.for_robot(robot, **narrower)
    sampled = _outcome(trajectory, robot, rom, by_extremes=False)
    bounded = _outcome(trajectory, robot, rom, by_extremes=True)
    assert sampled[0] == bounded[0], (sampled, bounded)
    if sampled[0] == "refused":
        assert bounded == sampled
        return
    exact, every = bounded[1].peaks, sampled[1].peaks        # exact extremes cover the samples
    tol = 1e-9
    assert np.all(exact.anatomical_min <= every.anatomical_min + tol)
    assert np.all(exact.anatomical_max >= every.anatomical_max - tol)
    assert np.all(exact.speed >= every.speed - tol)
    assert np.all(exact.acceleration >= every.acceleration - tol)
    assert exact.twist_min <= every.twist_min + tol and exact.twist_max >= every.twist_max - tol
    assert np.allclose(exact.speed, every.speed, rtol=1e-3)   # and are no looser than 0.1 %


def test_a_cases_list_that_refuses_and_accepts():
    """The cases above exercise both answers (else the comparison proves little)."""
    answers = set()
    for robot, exercise, options, narrower in CASES:
        trajectory = plan_exercise(robot, exercise, rom=RomProfile.for_robot(robot),
                                   **options).trajectory
        outcome = _outcome(trajectory, robot, RomProfile.for_robot(robot, **narrower), True)
        answers.add(outcome[0] if outcome[0] == "accepted" else outcome[4])
    assert {"accepted", "angle", "twist", "velocity", "acceleration"} <= answers, answers


def test_a_non_finite_coefficient_is_refused_by_the_check_by_extremes():
    trajectory = plan_exercise(EXO6, "elbow_lift", rom=RomProfile.for_robot(EXO6)).trajectory
    coefficients = trajectory.coefficients.copy()
    coefficients[1, 3, 3] = np.nan
    broken = PiecewiseQuintic(trajectory.durations_s, coefficients)
    sampled = _outcome(broken, EXO6, RomProfile.for_robot(EXO6), by_extremes=False)
    bounded = _outcome(broken, EXO6, RomProfile.for_robot(EXO6), by_extremes=True)
    assert bounded[0] == "refused" and bounded[1:4] == sampled[1:4]
