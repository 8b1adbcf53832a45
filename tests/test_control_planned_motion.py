"""A run's set-points from the trajectory's segments (PlannedMotion), sampled in windows as the
loop reaches them: bit for bit the plan's samples at the control rate, kilobytes across a pipe,
and the same run on the real controller and twin as the arrays made up front."""

import pickle

import numpy as np

from app.control.controller import Motion
from app.control.motion_source import CHUNK_TICKS, PlannedMotion, first_set_point, motion_chunks
from app.control.rehearsal import rehearse
from app.kinematics import load_robot
from app.safety import limits_for
from app.safety.interaction import interaction_limits_nm
from app.twin import TwinDriver
from app.trajectory import RomProfile, plan_exercise

ROBOT = load_robot("exo6")
ROM = RomProfile.for_robot(ROBOT)


def test_the_windows_are_the_plans_samples_bit_for_bit_and_cross_as_kilobytes():
    plan = plan_exercise(ROBOT, "elbow_lift", rom=ROM, repetitions=3)     # 60 s, 60 001 ticks
    motion = PlannedMotion(plan.trajectory, 0.001)
    samples = plan.sample(1000.0)
    windows = list(motion_chunks(motion))
    assert motion.n == len(samples.t_s) and len(windows) == -(-motion.n // CHUNK_TICKS)
    for name in ("q", "qd", "qdd"):
        joined = np.concatenate([getattr(w, name) for w in windows])
        assert np.array_equal(joined, getattr(samples, name)), name
    assert np.array_equal(first_set_point(motion), samples.q[0])
    crossed = pickle.loads(pickle.dumps(motion))
    assert len(pickle.dumps(motion)) < 20_000 and crossed.n == motion.n
    assert np.array_equal(crossed.window(41_000, 41_100).qd, samples.qd[41_000:41_100])


def test_a_planned_motion_runs_as_its_arrays_on_the_twin_in_blocks_and_tick_by_tick():
    plan = plan_exercise(ROBOT, "elbow_flexion", rom=ROM, duration_s=2, repetitions=1)
    samples = plan.sample(1000.0)
    limits = limits_for(ROBOT, ROM, interaction_max_nm=interaction_limits_nm(ROBOT.joint_names))
    runs = []
    for block_ticks in (1024, 1):
        for motion in (Motion(samples.q, samples.qd, samples.qdd),
                       PlannedMotion(plan.trajectory, 0.001)):
            twin = TwinDriver(ROBOT, realtime=False, q0=samples.q[0])
            twin.enable()
            try:
                summary = rehearse(twin, ROBOT, limits, motion, block_ticks=block_ticks)
            finally:
                twin.close()
            assert summary["status"] == "completed", summary["stop_reason"]
            runs.append(summary["recording"])
    for arrays, planned in (runs[:2], runs[2:]):
        assert arrays.n == planned.n >= len(samples.t_s)
        for name in ("q", "q_cmd", "tau_interaction"):
            assert np.array_equal(getattr(arrays, name), getattr(planned, name)), name
