"""Property: for random ROM profiles and exercises, a returned trajectory stays inside the ROM
limits and the caps at 1 kHz (checked here
independently; the twist at 10 kHz in test_humerus_twist.py), and a refusal names a
joint (or the twist) that really leaves them, at the time it names."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.exceptions import RateLimitViolation, RomViolation, TwistViolation
from app.kinematics import load_robot
from app.kinematics.twist import swing_twist_angle
from app.trajectory import (Keyframe, RomProfile, exercise_templates, keyframe_motion,
                            plan_exercise, validate)

ROBOTS = {robot_id: load_robot(robot_id) for robot_id in ("exo6", "exo7")}
TOL_RAD = 3e-9


@st.composite
def rom_profiles(draw, robot):
    joints = {}
    for spec in robot.model.joints:
        if draw(st.booleans()):
            lo = draw(st.floats(spec.min_deg, spec.max_deg))
            hi = draw(st.floats(lo, spec.max_deg))
            joints[spec.id] = (lo, hi)
    twist = None
    if draw(st.booleans()):
        lo = draw(st.floats(-90.0, 0.0))
        twist = (lo, draw(st.floats(max(lo, 0.0), 70.0)))
    return RomProfile.for_robot(robot, joints,
                                max_velocity_deg_s=draw(st.floats(2.0, 180.0)),
                                max_acceleration_deg_s2=draw(st.floats(2.0, 1000.0)),
                                humerus_twist_deg=twist)


def twist_from_frames(robot, q):
    """The humerus twist (n,) [rad], from the FK frames: the swing-twist of the humerus frame
    relative to its neutral about the neutral long axis (elbow -> shoulder), internal positive."""
    neutral = robot.frames(robot.q_from_anatomical(np.zeros(robot.dof)))
    axis = neutral[1, :3, 3] - neutral[3, :3, 3]
    return swing_twist_angle(robot.frames(q)[:, 3, :3, :3], neutral[3, :3, :3],
                             axis / np.linalg.norm(axis))


def _independent_check(robot, rom, trajectory):
    t = np.append(np.arange(0.0, trajectory.duration_s, 1e-3), trajectory.duration_s)
    samples = trajectory.at(t)
    anatomical = robot.anatomical_from_q(samples.q)
    assert np.all(anatomical >= rom.lo - TOL_RAD) and np.all(anatomical <= rom.hi + TOL_RAD)
    assert np.abs(samples.qd).max() <= rom.max_velocity * (1 + 1e-9)
    assert np.abs(samples.qdd).max() <= rom.max_acceleration * (1 + 1e-9)


def _refusal_is_real(robot, rom, refusal):
    at = refusal.trajectory.at(refusal.t_s)
    if isinstance(refusal, TwistViolation):
        frames = robot.frames(at.q)[0]
        if frames[3, 2, 3] > frames[1, 2, 3] + 0.99 * robot.model.segments_m["upper_arm"]:
            return                      # overhead: the frames alone do not define the twist
        twist = twist_from_frames(robot, at.q)[0]
        assert twist < rom.twist_lo - TOL_RAD or twist > rom.twist_hi + TOL_RAD
        assert refusal.field == "humerus_twist" and "humerus_twist" in str(refusal)
        wrapped = (refusal.value + 180.0) % 360.0 - 180.0     # the frames give (-180, 180]
        assert math.degrees(twist) == pytest.approx(wrapped, abs=1e-6)
        return
    j = robot.joint_names.index(refusal.joint)
    if isinstance(refusal, RomViolation):
        angle = robot.anatomical_from_q(at.q[0])[j]
        assert angle < rom.lo[j] - TOL_RAD or angle > rom.hi[j] + TOL_RAD
        assert math.degrees(angle) == pytest.approx(refusal.angle_deg, abs=1e-9)
        assert (refusal.lo_deg, refusal.hi_deg) == (rom.lo_deg[j], rom.hi_deg[j])
    else:
        value = at.qd[0, j] if refusal.quantity == "velocity" else at.qdd[0, j]
        cap = rom.max_velocity if refusal.quantity == "velocity" else rom.max_acceleration
        assert abs(value) > cap


@st.composite
def exercise_cases(draw):
    robot = ROBOTS[draw(st.sampled_from(sorted(ROBOTS)))]
    exercise = draw(st.sampled_from(sorted(t.id for t in exercise_templates().values()
                                           if t.available_on(robot))))
    options = {"duration_s": draw(st.floats(2.0, 30.0)), "repetitions": draw(st.integers(1, 2)),
               "warm_up_cycles": draw(st.integers(0, 2)),
               "fit_fraction": draw(st.none() | st.floats(0.3, 1.0))}
    return robot, exercise, draw(rom_profiles(robot)), options


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(exercise_cases())
def test_every_planned_exercise_stays_in_the_rom_or_is_refused_for_a_real_reason(case):
    robot, exercise, rom, options = case
    try:
        plan = plan_exercise(robot, exercise, rom=rom, **options)
    except (RomViolation, RateLimitViolation, TwistViolation) as refusal:
        _refusal_is_real(robot, rom, refusal)
        return
    _independent_check(robot, rom, plan.trajectory)
    if options["fit_fraction"] is not None:        # fitted: never refused for the ROM
        assert all(k.source != "measured" for k in plan.keyframes)


@settings(max_examples=40, deadline=None)
@given(st.sampled_from(sorted(ROBOTS)), st.integers(0, 2**32 - 1))
def test_random_splines_with_chosen_through_values_are_checked_honestly(robot_id, seed):
    """Keyframes inside the ROM with arbitrary through velocities and accelerations: they may
    overshoot; the validation either passes a trajectory that is truly inside, or names a joint
    that truly leaves."""
    robot, rng = ROBOTS[robot_id], np.random.default_rng(seed)
    rom = RomProfile.for_robot(robot, max_velocity_deg_s=rng.uniform(10, 180),
                               max_acceleration_deg_s2=rng.uniform(10, 1000))
    k = int(rng.integers(3, 7))
    anatomical = rng.uniform(rom.lo, rom.hi, size=(k, robot.dof))
    keys = [Keyframe(robot.q_from_anatomical(a)) for a in anatomical]
    v = rng.normal(0.0, 0.5, size=(k, robot.dof))
    a = rng.normal(0.0, 0.5, size=(k, robot.dof))
    v[[0, -1]], a[[0, -1]] = 0.0, 0.0
    motion = keyframe_motion(keys, rng.uniform(1.0, 6.0, size=k - 1), velocities=v,
                             accelerations=a)
    try:
        validate(motion.trajectory, robot, rom)
    except (RomViolation, RateLimitViolation, TwistViolation) as refusal:
        _refusal_is_real(robot, rom, refusal)
        return
    _independent_check(robot, rom, motion.trajectory)
