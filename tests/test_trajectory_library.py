"""The exercise library: templates as data, hand targets by IK with the posture as fallback,
single-joint exercises, parameters and typed errors."""

import math
import time

import numpy as np
import pytest

from app.exceptions import ExerciseFileError, InvalidInput, UnknownExercise
from app.kinematics import JOINT_ORDER, load_robot
from app.trajectory import RomProfile, exercise_template, exercise_templates, plan_exercise
from app.trajectory.targets import arm_length_m, q_from_posture, shoulder_centre_m


def test_the_library_has_the_contracts_exercises():
    ids = set(exercise_templates())
    assert {"elbow_lift", "touch_abdomen_back", "hand_to_mouth", "reach_forward",
            "reach_side"} <= ids
    assert set(JOINT_ORDER) <= ids


def test_single_joint_exercises_exist_for_exactly_the_robots_joints(robot):
    available = {t.id for t in exercise_templates().values() if t.available_on(robot)}
    assert set(robot.joint_names) <= available
    assert ("wrist_deviation" in available) == ("wrist_deviation" in robot.joint_names)


def test_touch_abdomen_back_defaults_to_three_times_in_20_s():
    template = exercise_template("touch_abdomen_back")
    assert template.defaults["repetitions"] == 3
    assert template.defaults["repetitions"] * template.defaults["duration_s"] == \
        pytest.approx(20.0)
    assert [k.hand for k in template.keyframes] == [False, True, True]


@pytest.mark.parametrize("segments", [{}, {"upper_arm": 0.33, "forearm": 0.30, "hand": 0.10}])
def test_hand_targets_are_solved_by_ik_and_scale_with_the_patient(segments):
    reference, robot = load_robot("exo7"), load_robot("exo7", **segments)
    plan = plan_exercise(robot, "touch_abdomen_back", repetitions=1)
    template = exercise_template("touch_abdomen_back")
    for key, planned in zip(template.keyframes, plan.keyframes):
        if not key.hand:
            continue
        assert planned.source == "ik"
        q_ref = q_from_posture(reference, key.posture_deg)
        relative = (reference.fk(q_ref)[:3, 3] - shoulder_centre_m(reference)) \
            / arm_length_m(reference)
        target = shoulder_centre_m(robot) + arm_length_m(robot) * relative
        assert np.linalg.norm(robot.fk(planned.q)[:3, 3] - target) < 1e-6
        if not segments:
            assert np.allclose(planned.q, q_from_posture(robot, key.posture_deg), atol=1e-7)


def test_touch_abdomen_back_uses_ik_on_exo6_and_falls_back_to_the_posture_when_it_must():
    plan = plan_exercise(load_robot("exo6"), "touch_abdomen_back")
    assert [k.source for k in plan.keyframes[:3]] == ["posture", "ik", "ik"]
    # exo6's two-axis wrist cannot keep the hand's orientation for other arm proportions
    odd = load_robot("exo6", upper_arm=0.27, forearm=0.24, hand=0.07)
    plan = plan_exercise(odd, "touch_abdomen_back")
    assert plan.keyframes[1].source == "posture"
    assert any(a.startswith("ik fallback: abdomen: hand target") for a in plan.adjustments)


def test_a_single_joint_exercise_moves_only_its_joint_through_the_fraction(exo7):
    rom = RomProfile.for_robot(exo7, {"elbow_flexion": (20.0, 120.0),
                                      "shoulder_flexion": (30.0, 90.0)})
    plan = plan_exercise(exo7, "elbow_flexion", rom=rom, fraction=0.5)
    samples = plan.sample(100.0)
    anatomical = np.degrees(exo7.anatomical_from_q(samples.q))
    j = exo7.joint_names.index("elbow_flexion")
    assert anatomical[:, j].min() == pytest.approx(70.0 - 25.0)
    assert anatomical[:, j].max() == pytest.approx(70.0 + 25.0)
    others = np.delete(anatomical, j, axis=1)
    assert np.ptp(others, axis=0).max() < 1e-9
    # the template holds shoulder flexion at 10 deg: outside this patient's range, so the
    # nearest point of it (30 deg), and the plan says so
    assert others[0, exo7.joint_names.index("shoulder_flexion")] == pytest.approx(30.0)
    assert any(a.startswith("held: shoulder_flexion at 30.0 deg") for a in plan.adjustments)


def test_unknown_and_unavailable_exercises_are_refused_with_the_known_ones(exo6):
    with pytest.raises(UnknownExercise) as error:
        plan_exercise(exo6, "juggling")
    assert error.value.field == "exercise" and "elbow_lift" in error.value.allowed
    with pytest.raises(UnknownExercise):
        plan_exercise(exo6, "hand_to_mouth")            # exo6's elbow stops at 105 deg
    with pytest.raises(UnknownExercise):
        plan_exercise(exo6, "wrist_deviation")


@pytest.mark.parametrize("options, field", [({"duration_s": -5.0}, "duration_s"),
                                            ({"duration_s": 0.0}, "duration_s"),
                                            ({"duration_s": 1e-300}, "duration_s"),
                                            ({"duration_s": 0.099}, "duration_s"),
                                            ({"duration_s": 600.5}, "duration_s"),
                                            ({"duration_s": float("nan")}, "duration_s"),
                                            ({"repetitions": 0}, "repetitions"),
                                            ({"repetitions": 2.5}, "repetitions"),
                                            ({"hold_s": -1.0}, "hold_s"),
                                            ({"fraction": 0.5}, "fraction")])
def test_bad_parameters_are_refused_naming_them(exo6, options, field):
    with pytest.raises(InvalidInput) as error:
        plan_exercise(exo6, "elbow_lift", **options)
    assert error.value.field == field


def test_plan_exercise_itself_bounds_a_plan_to_1800_s_before_sampling_it(exo6):
    """The bounds hold for Python and CLI callers, not only the API: 200 repetitions of 600 s
    (which once took 24 GB) are refused before any sample is made, naming how many fit."""
    start = time.perf_counter()
    with pytest.raises(InvalidInput) as error:
        plan_exercise(exo6, "elbow_lift", duration_s=600.0, repetitions=200)
    assert time.perf_counter() - start < 5.0                  # refused, not sampled
    assert (error.value.field, error.value.value) == ("repetitions", 200)
    assert error.value.allowed.startswith("repetitions + warm_up_cycles <= 3") \
        and "at most 1800 s" in error.value.allowed
    assert plan_exercise(exo6, "elbow_lift", duration_s=600.0, repetitions=3).duration_s \
        == pytest.approx(1800.0)                              # the ceiling itself plans
    slow = RomProfile.for_robot(exo6, max_velocity_deg_s=0.1)  # one move stretched past it
    with pytest.raises(InvalidInput) as error:
        plan_exercise(exo6, "elbow_lift", rom=slow, repetitions=1)
    assert error.value.field == "duration_s" and error.value.value > 1800.0


_HEADER = "name = 'n'\ndescription = 'd'\nsource = 's'\nrobots = ['exo6']\n"
_PARAMETERS = "[parameters]\nduration_s = 1\nrepetitions = 1\n"
_KEY_B = "[[keyframes]]\nname = 'b'\nshare = 1\n"


@pytest.mark.parametrize("text, field", [
    (_HEADER + "id = 'x'\n", "parameters"),
    (_HEADER + "[parameters]\nduration_s = -1\nrepetitions = 1\n", "parameters.duration_s"),
    (_HEADER + "[parameters]\nspeed = 1\n", "parameters.speed"),
    (_HEADER + "id = 'x'\n" + _PARAMETERS + _KEY_B, "keyframes"),
    (_HEADER + "id = 'x'\n" + _PARAMETERS + "[[keyframes]]\nname = 'a'\nshare = 1\n"
     "posture_deg = {elbow = 3}\n" + _KEY_B, "keyframes[0].posture_deg.elbow"),
    (_HEADER + "id = 'x'\n" + _PARAMETERS + "[[keyframes]]\nname = 'a'\nshare = 0\n" + _KEY_B,
     "keyframes[0].share"),
    (_HEADER + "id = 'x'\n" + _PARAMETERS + "[[keyframes]]\nname = 'a'\nshare = 1\n"
     "stop = 'yes'\n" + _KEY_B, "keyframes[0].stop"),
    ("this is not toml", "(file)"),
])
def test_a_malformed_template_file_is_refused_naming_file_and_field(tmp_path, text, field):
    (tmp_path / "bad.toml").write_text(text)
    with pytest.raises(ExerciseFileError) as error:
        exercise_templates(tmp_path)
    assert error.value.field == field and "bad.toml" in str(error.value)


def test_every_default_plan_is_inside_the_device_limits(robot):
    for template in exercise_templates().values():
        if template.available_on(robot):
            plan = plan_exercise(robot, template.id)
            assert plan.validated.samples_checked >= 1000 * plan.duration_s
            assert math.isfinite(plan.duration_s)
