"""The humerus twist: its definition (checked against the FK frames), the coupled limit in
planning (the four twisting prescriptions of the review, everyday templates, a 10 kHz property
test) and in the supervisor (a commanded and a measured twist violation trip it)."""

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.cli import main
from app.control.driver import JointState
from app.exceptions import InvalidInput, TwistViolation
from app.kinematics import load_robot
from app.kinematics.twist import swing_twist_angle
from app.safety import Supervisor, limits_for
from app.trajectory import RomProfile, exercise_templates, plan_exercise

ROBOTS = {robot_id: load_robot(robot_id) for robot_id in ("exo6", "exo7")}
TOL_RAD = 3e-9


def humerus_rotation(robot, q):
    """R_base_humerus (n, 3, 3) from the first three D-H rows, Rz(q_i)·Rx(alpha_i), written
    here independently of the robot's FK code (and checked against it below)."""
    R = np.broadcast_to(np.eye(3), (len(q), 3, 3))
    for i, link in enumerate(robot.model.links[:3]):
        c, s = np.cos(q[:, i]), np.sin(q[:, i])
        ca, sa = math.cos(link.alpha), math.sin(link.alpha)
        step = np.zeros((len(q), 3, 3))
        step[:, 0, 0], step[:, 0, 1], step[:, 0, 2] = c, -s * ca, s * sa
        step[:, 1, 0], step[:, 1, 1], step[:, 1, 2] = s, c * ca, -c * sa
        step[:, 2, 1], step[:, 2, 2] = sa, ca
        R = R @ step
    return R


def twist_from_frames(robot, q):
    """The swing-twist angle of the humerus from its neutral, about the neutral long axis
    (elbow -> shoulder), in (-pi, pi]: the definition, computed from rotation matrices."""
    q = np.atleast_2d(q)
    neutral_q = robot.q_from_anatomical(np.zeros(robot.dof))
    frames = robot.frames(neutral_q)
    axis = frames[1, :3, 3] - frames[3, :3, 3]
    return swing_twist_angle(humerus_rotation(robot, q), frames[3, :3, :3],
                             axis / np.linalg.norm(axis))


def swing_from_frames(robot, q):
    """The humerus's swing from its neutral [rad]: where it is pi (overhead) the twist is not
    defined by the frames alone."""
    q = np.atleast_2d(q)
    frames = robot.frames(robot.q_from_anatomical(np.zeros(robot.dof)))
    axis = frames[1, :3, 3] - frames[3, :3, 3]
    axis /= np.linalg.norm(axis)
    moved = humerus_rotation(robot, q) @ frames[3, :3, :3].T @ axis
    return np.arccos(np.clip(moved @ axis, -1.0, 1.0))


def wrapped(angle):
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


@pytest.mark.parametrize("robot_id", sorted(ROBOTS))
def test_the_closed_form_twist_is_the_swing_twist_of_the_fk_frames(robot_id, rng):
    robot = ROBOTS[robot_id]
    q = rng.uniform(robot.q_limits[0], robot.q_limits[1], size=(20000, robot.dof))
    assert np.allclose(humerus_rotation(robot, q[:50]), robot.frames(q[:50])[:, 3, :3, :3],
                       atol=1e-12)
    frames = robot.frames(q)
    up = frames[:, 1, :3, 3] - frames[:, 3, :3, 3]
    elevation = np.degrees(np.arccos(-up[:, 2] / np.linalg.norm(up, axis=1)))
    away_from_overhead = elevation < 175.0          # the decomposition is singular at 180°
    difference = wrapped(robot.humerus_twist(q) - twist_from_frames(robot, q))
    assert np.abs(difference[away_from_overhead]).max() < 1e-7    # round-off near overhead


def test_internal_rotation_is_a_positive_twist_and_a_swing_is_none(exo7):
    def twist_deg(**anatomical_deg):
        a = np.zeros(exo7.dof)
        for name, value in anatomical_deg.items():
            a[exo7.joint_names.index(name)] = math.radians(value)
        return math.degrees(exo7.humerus_twist(exo7.q_from_anatomical(a)))
    assert twist_deg(shoulder_rotation=30) == pytest.approx(30)           # at the side
    assert twist_deg(shoulder_flexion=90) == pytest.approx(0)             # a swing forward
    # Plane 90° (frontal) at neutral rotation: the forearm of a bent elbow points up, which is
    # 90° of external rotation; the per-joint angles read 0.
    assert twist_deg(shoulder_abduction=90, shoulder_flexion=90) == pytest.approx(-90)


def _plan(capsys, *argv):
    code = main(["plan", *argv, "--json"])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("argv", [
    ("shoulder_abduction", "--robot", "exo7", "--rom", "shoulder_flexion", "0", "10"),
    ("shoulder_abduction", "--robot", "exo7", "--rom", "shoulder_flexion", "0", "10", "--rom",
     "shoulder_rotation", "-90", "-80", "--fraction", "1"),
    ("shoulder_rotation", "--robot", "exo7", "--rom", "shoulder_abduction", "120", "135"),
    ("shoulder_abduction", "--robot", "exo6", "--rom", "shoulder_flexion", "0", "20"),
])
def test_the_four_twisting_prescriptions_are_refused_or_stay_in_the_twist_range(capsys, argv):
    code, out, err = _plan(capsys, *argv, "--rate-hz", "100")
    robot = ROBOTS[argv[2]]
    if code != 0:
        assert code == 2 and "humerus_twist reaches" in err and "-90.00°..70.00°" in err
        assert "held posture" in err                  # clamped into a twisting pose: said so
        # The same plan in Python: the refused sample's twist, computed from its FK frames,
        # is the value named, and it is outside the range.
        joints = {argv[i + 1]: (float(argv[i + 2]), float(argv[i + 3]))
                  for i, a in enumerate(argv) if a == "--rom"}
        fraction = float(argv[argv.index("--fraction") + 1]) if "--fraction" in argv else None
        with pytest.raises(TwistViolation) as refusal:
            plan_exercise(robot, argv[0], rom=RomProfile.for_robot(robot, joints),
                          fraction=fraction)
        twist = math.degrees(twist_from_frames(robot, refusal.value.trajectory.at(
            refusal.value.t_s).q)[0])
        assert f"humerus_twist reaches {twist:.2f}°" in err
        assert twist < -90.0 or twist > 70.0
        return
    q = np.radians(json.loads(out)["q_deg"])
    twist = twist_from_frames(robot, q)
    assert twist.min() >= math.radians(-90) - TOL_RAD and twist.max() <= math.radians(70) + TOL_RAD


def test_the_held_posture_clamped_into_a_twist_is_refused_with_the_reason(exo7):
    rom = RomProfile.for_robot(exo7, {"shoulder_abduction": (120, 135)})
    with pytest.raises(TwistViolation, match=r"humerus_twist reaches -1\d\d\.\d\d°.*"
                                             r"shoulder_abduction at 120\.0 deg") as refusal:
        plan_exercise(exo7, "shoulder_rotation", rom=rom)
    assert refusal.value.field == "humerus_twist" and refusal.value.allowed == "-90.00..70.00 deg"


@pytest.mark.parametrize("robot_id", sorted(ROBOTS))
@pytest.mark.parametrize("exercise", ["elbow_lift", "touch_abdomen_back", "reach_forward",
                                      "reach_side", "shoulder_abduction", "shoulder_rotation"])
def test_everyday_templates_plan_inside_the_default_twist_range(robot_id, exercise):
    robot = ROBOTS[robot_id]
    plan = plan_exercise(robot, exercise)
    twist = twist_from_frames(robot, plan.sample(1000.0).q)
    assert twist.min() >= math.radians(-90) - TOL_RAD and twist.max() <= math.radians(70) + TOL_RAD


def test_a_narrowed_twist_range_is_enforced_and_a_wider_one_refused(exo7):
    narrow = RomProfile.for_robot(exo7, humerus_twist_deg=(-40, 60))
    with pytest.raises(TwistViolation, match=r"humerus_twist reaches -40\.\d\d°.*-40\.00°..60"):
        plan_exercise(exo7, "reach_side", rom=narrow)
    with pytest.raises(InvalidInput, match=r"rom\.humerus_twist\.min_deg"):
        RomProfile.for_robot(exo7, humerus_twist_deg=(-100, 60))
    with pytest.raises(InvalidInput, match=r"rom\.humerus_twist"):
        RomProfile.for_robot(exo7, humerus_twist_deg=(30, 10))
    document = narrow.to_document()
    assert document["humerus_twist"] == {"min_deg": pytest.approx(-40), "max_deg": pytest.approx(60)}
    assert RomProfile.from_document(exo7, document).twist_lo == pytest.approx(math.radians(-40))


@st.composite
def twist_cases(draw):
    robot = ROBOTS[draw(st.sampled_from(sorted(ROBOTS)))]
    exercise = draw(st.sampled_from(sorted(t.id for t in exercise_templates().values()
                                           if t.available_on(robot))))
    joints = {}
    for spec in robot.model.joints[:3]:            # the shoulder: what the twist depends on
        if draw(st.booleans()):
            lo = draw(st.floats(spec.min_deg, spec.max_deg))
            joints[spec.id] = (lo, draw(st.floats(lo, spec.max_deg)))
    twist = None
    if draw(st.booleans()):
        lo = draw(st.floats(-90.0, 0.0))
        twist = (lo, draw(st.floats(0.0, 70.0)))
    rom = RomProfile.for_robot(robot, joints, humerus_twist_deg=twist,
                               max_velocity_deg_s=draw(st.floats(20.0, 120.0)),
                               max_acceleration_deg_s2=draw(st.floats(40.0, 600.0)))
    options = {"duration_s": draw(st.floats(2.0, 8.0)), "repetitions": draw(st.integers(1, 2)),
               "fit_fraction": draw(st.none() | st.floats(0.3, 1.0))}
    if exercise_templates()[exercise].joint is not None:
        options["fraction"] = draw(st.floats(0.1, 1.0))
    return robot, exercise, rom, options


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(twist_cases())
def test_no_validated_plan_leaves_the_twist_range_at_10_khz(case):
    robot, exercise, rom, options = case
    try:
        plan = plan_exercise(robot, exercise, rom=rom, **options)
    except TwistViolation as refusal:                # a refusal names a real twist
        q = refusal.trajectory.at(refusal.t_s).q
        if swing_from_frames(robot, q)[0] < np.radians(175.0):
            twist = twist_from_frames(robot, q)[0]
            assert twist < rom.twist_lo - TOL_RAD or twist > rom.twist_hi + TOL_RAD
        return
    except InvalidInput:
        return
    except Exception as refusal:                     # a ROM or cap refusal is another test's
        assert type(refusal).__name__ in ("RomViolation", "RateLimitViolation")
        return
    t = np.linspace(0.0, plan.duration_s, int(plan.duration_s * 10_000) + 1)
    q = plan.trajectory.at(t).q
    defined = swing_from_frames(robot, q) < np.radians(175.0)     # not overhead
    twist = twist_from_frames(robot, q[defined])       # none when the whole plan is overhead
    assert np.all(twist >= rom.twist_lo - TOL_RAD) and np.all(twist <= rom.twist_hi + TOL_RAD)


def _supervisor_at(robot, rom):
    limits = limits_for(robot, rom, interaction_max_nm=None)
    return Supervisor(limits, robot.joint_names, 0.001)


def _state(q, seq=0):
    z = np.zeros(len(q))
    return JointState(seq * 1e-3, seq, np.asarray(q, float), z, z, z, None)


def test_the_supervisor_trips_on_a_commanded_twist_beyond_the_range(exo7):
    rom = RomProfile.for_robot(exo7, humerus_twist_deg=(-30, 30))
    sup = _supervisor_at(exo7, rom)
    a = np.zeros(exo7.dof)
    a[exo7.joint_names.index("shoulder_flexion")] = math.radians(20)
    a[exo7.joint_names.index("shoulder_rotation")] = math.radians(25)
    q = exo7.q_from_anatomical(a)
    z = np.zeros(exo7.dof)
    assert sup.check(_state(q), q, z, z, 0.0) is None          # 25° internal: inside
    a[exo7.joint_names.index("shoulder_abduction")] = math.radians(-6)   # plane -6°: twist 31°
    q_cmd = exo7.q_from_anatomical(a)
    assert np.all((q_cmd >= sup.limits.q_lo) & (q_cmd <= sup.limits.q_hi))  # every joint inside
    event = sup.check(_state(q_cmd, 1), q_cmd, z, z, 0.0)   # measured: inside the 2° margin
    assert event.kind == "humerus_twist" and event.joint is None and not event.power_off
    assert event.message.startswith("commanded humerus_twist reaches 31.00°")
    assert event.value == pytest.approx(math.radians(31)) and event.limit == pytest.approx(
        math.radians(30))


def test_the_supervisor_trips_on_a_measured_twist_beyond_the_range_and_margin(exo7):
    rom = RomProfile.for_robot(exo7, humerus_twist_deg=(-30, 30))
    sup = _supervisor_at(exo7, rom)
    a = np.zeros(exo7.dof)
    a[exo7.joint_names.index("shoulder_flexion")] = math.radians(20)
    a[exo7.joint_names.index("shoulder_rotation")] = math.radians(-20)
    a[exo7.joint_names.index("shoulder_abduction")] = math.radians(9.9)     # twist -29.9°
    q_cmd = exo7.q_from_anatomical(a)
    z = np.zeros(exo7.dof)
    measured = a.copy()
    measured[exo7.joint_names.index("shoulder_abduction")] = math.radians(11.5)  # twist -31.5°
    assert sup.check(_state(exo7.q_from_anatomical(measured)), q_cmd, z, z, 0.0) is None
    measured[exo7.joint_names.index("shoulder_abduction")] = math.radians(12.5)  # twist -32.5°
    event = sup.check(_state(exo7.q_from_anatomical(measured), 1), q_cmd, z, z, 0.0)
    assert event.kind == "humerus_twist"
    assert event.message.startswith("measured humerus_twist reaches -32.50°")
