"""Every exercise, on both robots, is continuous in q, qd and qdd across every keyframe; through
keyframes keep moving, stop and dwell keyframes rest."""

import numpy as np
import pytest

from app.exceptions import TrajectoryRefused
from app.kinematics import load_robot
from app.trajectory import (Keyframe, RomProfile, boundary_jumps, exercise_templates,
                            keyframe_motion, plan_exercise)
from app.trajectory.piecewise import PiecewiseQuintic
from app.trajectory.validation import validate

CASES = [(robot_id, exercise_id) for robot_id in ("exo6", "exo7")
         for exercise_id, template in sorted(exercise_templates().items())
         if template.available_on(load_robot(robot_id))]
EPS_S = 1e-6


def _jumps_at(trajectory, t_s):
    """|value after - value before| across t_s, from samples EPS_S either side."""
    inner = t_s[(t_s > EPS_S) & (t_s < trajectory.duration_s - EPS_S)]
    before, after = trajectory.at(inner - EPS_S), trajectory.at(inner + EPS_S)
    return [np.abs(a - b).max(initial=0.0) for a, b in zip(after[1:], before[1:])]


@pytest.mark.parametrize("robot_id, exercise_id", CASES)
@pytest.mark.parametrize("options", [{}, {"repetitions": 2, "warm_up_cycles": 2}])
def test_q_qd_qdd_are_continuous_across_every_keyframe(robot_id, exercise_id, options):
    plan = plan_exercise(load_robot(robot_id), exercise_id, **options)
    trajectory = plan.trajectory
    for name, jump in zip(("q", "qd", "qdd"), boundary_jumps(trajectory)):
        assert jump.max(initial=0.0) < 1e-9, name            # segment ends agree exactly
    keyframe_times = np.array([k.t_s for k in plan.keyframes])
    # Across a break, a continuous quantity changes by about 2ε times its derivative's size;
    # a step would change it by a good part of its own size.
    q, qd, qdd = _jumps_at(trajectory, trajectory.breaks_s)
    samples = trajectory.sample(1000.0)
    v_max, a_max = np.abs(samples.qd).max(), np.abs(samples.qdd).max()
    assert q <= 2 * EPS_S * v_max * 1.01 + 1e-12
    assert qd <= 2 * EPS_S * a_max * 1.01 + 1e-12
    assert qdd <= 1e-3 * a_max + 1e-12
    assert set(np.round(keyframe_times, 9)) <= set(np.round(trajectory.breaks_s, 9))


def test_a_through_keyframe_is_passed_at_speed_and_a_stop_keyframe_at_rest():
    q = np.radians([[0.0, 0.0], [30.0, 20.0], [60.0, 0.0]])     # joint 1 monotone, 2 reverses
    through = keyframe_motion([Keyframe(k) for k in q], [2.0, 2.0])
    at = through.trajectory.at(through.arrival_s)
    slope = np.radians(15.0)                                   # both moves: 30 deg in 2 s
    assert at.qd[1, 0] == pytest.approx(slope, rel=1e-12)      # harmonic mean of equal slopes
    assert at.qd[1, 1] == 0.0 and at.qdd[1, 1] < 0.0           # turns over at its maximum
    stopped = keyframe_motion([Keyframe(q[0]), Keyframe(q[1], stop=True), Keyframe(q[2])],
                              [2.0, 2.0])
    at = stopped.trajectory.at(stopped.arrival_s)
    assert np.abs(at.qd[1]).max() == 0.0 and np.abs(at.qdd[1]).max() == 0.0


@pytest.mark.parametrize("robot_id", ["exo6", "exo7"])
def test_exercise_keyframes_turn_without_stalling_unless_they_stop(robot_id):
    robot = load_robot(robot_id)
    plan = plan_exercise(robot, "touch_abdomen_back", repetitions=2)
    at = plan.trajectory.at([k.t_s for k in plan.keyframes])
    # Each of its keyframes is a turning point of the joints that move there: the velocity
    # passes through zero with the acceleration of the turn, never a rest with qd = qdd = 0.
    assert np.all(np.abs(at.qdd[1:-1]).max(axis=1) > 1e-3)
    lift = plan_exercise(robot, "elbow_lift", repetitions=2)
    at = lift.trajectory.at([k.t_s for k in lift.keyframes])
    assert np.abs(at.qd).max() < 1e-12 and np.abs(at.qdd).max() < 1e-12   # its keyframes stop


def test_a_dwell_holds_still_for_hold_s(exo7):
    plan = plan_exercise(exo7, "reach_forward", repetitions=1, hold_s=2.0)
    arrive = next(k.t_s for k in plan.keyframes if k.name == "forward")
    held = plan.trajectory.at(np.linspace(arrive, arrive + 2.0, 50))
    assert np.ptp(held.q, axis=0).max() < 1e-12 and np.abs(held.qd).max() < 1e-12
    assert plan.keyframes[-1].t_s - arrive > 2.0


def _refusal_body(trajectory, robot, rom):
    """The refusal of ``validate`` and the body the API's one error mapping makes of it."""
    from app.api.errors import _console_body
    with pytest.raises(TrajectoryRefused) as refusal:
        validate(trajectory, robot, rom)
    return refusal.value, _console_body(refusal.value)


def test_a_jump_a_motion_not_at_rest_or_another_robots_rom_is_refused_naming_what():
    exo6 = load_robot("exo6")
    rom = RomProfile.for_robot(exo6)
    good = plan_exercise(exo6, "elbow_lift").trajectory
    elbow = exo6.joint_names.index("elbow_flexion")
    b = good.coefficients.copy()
    b[1, 0, elbow] += 0.01                       # segment 1 starts 0.01 rad off: a jump
    refusal, body = _refusal_body(PiecewiseQuintic(good.durations_s, b), exo6, rom)
    assert "position jumps" in body["detail"]
    assert (body["field"], body["t_s"]) == ("elbow_flexion", pytest.approx(good.start_s[1]))
    assert body["value"] == pytest.approx(0.01) and body["allowed"].startswith("a position jump")
    b = good.coefficients[:1].copy()
    b[0, 1, elbow] += 0.05                       # one segment, moving at its start
    refusal, body = _refusal_body(PiecewiseQuintic(good.durations_s[:1], b), exo6, rom)
    assert "start and end at rest" in body["detail"] and body["field"] == "elbow_flexion"
    assert body["value"] > 0 and "at the start and end" in body["allowed"]
    refusal, body = _refusal_body(good, exo6, RomProfile.for_robot(load_robot("exo7")))
    assert (body["field"], body["value"]) == ("rom.robot", "exo7") and "exo6" in body["allowed"]
