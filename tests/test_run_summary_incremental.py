"""The run summary is read from statistics folded in as the recording grows (issue 16): the
same numbers as reducing the whole recording at the end, in blocks and tick by tick, with
and without a stop."""

import numpy as np
import pytest

from app.control.controller import Motion
from app.control.recording import PHASES
from app.control.rehearsal import rehearse
from app.control.run_stats import RunStats
from app.kinematics import load_robot
from app.safety import limits_for
from app.safety.interaction import interaction_limits_nm
from app.trajectory import RomProfile, plan_exercise
from app.twin import ArmWeight, TwinDriver


def _from_the_arrays(rec, robot) -> dict:
    """The summary's numbers computed from the stacked recording, as before issue 16."""
    moving = rec.phase == PHASES.index("motion")
    err = np.degrees(rec.tracking_error()[moving])
    anatomical = np.degrees(robot.anatomical_from_q(rec.q))
    return {
        "duration_s": float(rec.t_s[-1] - rec.t_s[0]),
        "tracking_rms_deg": float(np.sqrt(np.mean(err ** 2))),
        "tracking_max_deg": float(np.abs(err).max()),
        "tracking_rms_by_joint_deg": np.sqrt(np.mean(err ** 2, axis=0)),
        "rom_achieved_deg": {name: [float(anatomical[:, j].min()), float(anatomical[:, j].max())]
                             for j, name in enumerate(robot.joint_names)},
        "peak_velocity_deg_s": float(np.degrees(np.abs(rec.qd).max())),
        "max_torque_nm": float(np.abs(rec.tau_motor).max()),
        "max_torque_by_joint_nm": np.abs(rec.tau_motor).max(axis=0),
        "max_interaction_torque_nm": float(np.abs(rec.tau_interaction).max()),
        "max_interaction_by_joint_nm": np.abs(rec.tau_interaction).max(axis=0),
    }


@pytest.mark.parametrize("robot_id, block_ticks, stop_at_s", [
    ("exo6", 1024, None), ("exo6", 1, 1.2), ("exo7", 1024, 1.5), ("exo7", 1, None)])
def test_the_summary_from_running_statistics_equals_the_one_from_the_whole_recording(
        robot_id, block_ticks, stop_at_s):
    robot = load_robot(robot_id)
    rom = RomProfile.for_robot(robot)
    samples = plan_exercise(robot, "elbow_lift", rom=rom).sample(1000)
    n = 2500
    motion = Motion(samples.q[:n], samples.qd[:n], samples.qdd[:n])
    limits = limits_for(robot, rom, interaction_max_nm=interaction_limits_nm(robot.joint_names))
    twin = TwinDriver(robot, q0=motion.q[0])
    twin.enable()
    summary = rehearse(twin, robot, limits, motion, arm_weight=ArmWeight(robot),
                       block_ticks=block_ticks, stop_at_s=stop_at_s,
                       torque_limits_nm=np.full(robot.dof, 10.0))
    rec = summary["recording"]
    assert summary["status"] == ("completed" if stop_at_s is None else "stopped")
    assert (rec.stats().stop_samples > 0) == (stop_at_s is not None)
    expected = _from_the_arrays(rec, robot)
    for key, value in expected.items():
        got = summary[key]
        if isinstance(value, np.ndarray):
            got = np.array([got[name] for name in robot.joint_names])
        if key.startswith("tracking_rms"):        # summed in sample order: equal to rounding
            np.testing.assert_allclose(got, value, rtol=1e-12, err_msg=key)
        else:                                     # extremes: the very same numbers
            assert np.array_equal(got, value) if isinstance(value, np.ndarray) else \
                got == value, key
    limit_use = np.array([summary["torque_use_by_joint"][j] for j in robot.joint_names])
    assert np.array_equal(limit_use, expected["max_torque_by_joint_nm"] / 10.0)
    if stop_at_s is not None:
        assert summary["stop_distance_deg"] is not None


def test_running_statistics_let_nan_through_as_numpy_does():
    stats = RunStats(2)
    block = {"t_s": np.arange(3.0), "phase": np.full(3, PHASES.index("motion"), np.int8),
             "q": np.array([[0.0, 1.0], [np.nan, 2.0], [3.0, -1.0]]),
             "qd": np.array([[0.0, -4.0], [1.0, 2.0], [3.0, np.nan]]),
             "q_cmd": np.zeros((3, 2)), "tau_motor": np.ones((3, 2)),
             "tau_interaction": -np.ones((3, 2))}
    stats.add(block)
    assert np.isnan(stats.q_min[0]) and np.isnan(stats.q_max[0])
    assert (stats.q_min[1], stats.q_max[1]) == (-1.0, 2.0)
    assert stats.speed_max[0] == 3.0 and np.isnan(stats.speed_max[1])
    assert np.isnan(stats.tracking_sq_sum[0]) and stats.tracking_sq_sum[1] == 6.0
    assert stats.motion_samples == 3 and stats.stop_samples == 0
    assert (stats.t_first_s, stats.t_last_s, stats.samples) == (0.0, 2.0, 3)
