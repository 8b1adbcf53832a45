"""The twin's compiled block loop and the compiled arm RNE are the tick-by-tick path's numbers:
bit for bit for every patient model, through a diverging physics state, and MuJoCo's own mj_rne
to rounding."""

import mujoco
import numpy as np
import pytest

from app.kinematics import load_robot
from app.trajectory import RomProfile, plan_exercise
from app.twin import ArmDynamics, TwinDriver
from app.twin.arm_rne import chain_table, rne_rows

ROBOT = load_robot("exo6")
LIFT = plan_exercise(ROBOT, "elbow_lift", rom=RomProfile.for_robot(ROBOT)).sample(1000)
FIELDS = ("t_s", "seq", "q", "qd", "tau_motor", "tau_interaction")


def _ticks(twin, q, qd):
    """The tick-by-tick path: read, command, sync per set-point; the samples as columns."""
    rows = []
    for q_i, qd_i in zip(q, qd):
        rows.append(twin.read())
        if twin.fault is not None:
            break
        twin.command(q_i, qd_i)
        twin.sync()
    return {name: np.array([getattr(r, name) for r in rows]) for name in FIELDS}, rows[-1]


@pytest.mark.parametrize("patient", ["relaxed", "spastic", "stiff"])
def test_a_block_is_the_tick_by_tick_run_bit_for_bit_for_every_patient(patient):
    n = 2500                 # the lift's elbow passes the spastic catch within it
    by_block, by_tick = (TwinDriver(ROBOT, patient=patient, q0=LIFT.q[0]) for _ in range(2))
    by_block.enable()
    by_tick.enable()
    states = by_block.run_block(LIFT.q[:n], LIFT.qd[:n])
    ticks, _ = _ticks(by_tick, LIFT.q[:n], LIFT.qd[:n])
    for name in FIELDS:
        assert np.array_equal(getattr(states, name), ticks[name]), name
    after_block, after_ticks = by_block.read(), by_tick.read()
    assert all(np.array_equal(getattr(after_block, f), getattr(after_ticks, f)) for f in FIELDS)
    if patient == "spastic":
        assert np.abs(states.tau_interaction[:, 3]).max() > 1.0     # the catch was in it


def test_a_block_that_diverges_ends_at_the_faulted_sample_as_tick_by_tick(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)                # MuJoCo logs its warning to MUJOCO_LOG.TXT
    by_block, by_tick = (TwinDriver(ROBOT, q0=LIFT.q[0]) for _ in range(2))
    for twin in (by_block, by_tick):
        twin.enable()
        twin.run_block(LIFT.q[:30], LIFT.qd[:30])
        twin.data.qvel[3] = 1e12               # beyond MuJoCo's bound: it resets the state
    states = by_block.run_block(LIFT.q[30:80], LIFT.qd[30:80])
    ticks, last = _ticks(by_tick, LIFT.q[30:80], LIFT.qd[30:80])
    assert states.n == 2 and states.fault == "physics state not finite (the twin diverged)"
    assert last.fault == states.fault
    assert np.array_equal(states.q[1], states.q[0])           # back at the last measured pose
    for name in FIELDS:
        assert np.array_equal(getattr(states, name), ticks[name]), name
    assert by_block.read().seq == by_tick.read().seq == 31 and not by_block.powered


@pytest.mark.parametrize("robot_name", ["exo6", "exo7"])
def test_the_compiled_arm_rne_is_mujocos_mj_rne(robot_name):
    arm = ArmDynamics(load_robot(robot_name), patient="stiff", body_mass_kg=95.0)
    m, d = arm.model, arm.data
    rng = np.random.default_rng(11)
    q, qd, qdd = (rng.uniform(-3, 3, (200, arm.dof)) * scale for scale in (1, 3, 30))
    ours = np.empty_like(q)
    rne_rows(chain_table(m), q, qd, qdd, ours)
    for i in range(len(q)):
        d.qpos[:], d.qvel[:], d.qacc[:] = q[i], qd[i], qdd[i]
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        theirs = np.empty(arm.dof)
        mujoco.mj_rne(m, d, 1, theirs)
        assert ours[i] == pytest.approx(theirs, abs=1e-12, rel=1e-12)
    row = np.empty(arm.dof)
    arm.rne_into(q[7], qd[7], qdd[7], row)                   # one sample: the same numbers
    assert np.array_equal(row, ours[7])
    nan = q[:1].copy()
    nan[0, 2] = np.nan
    arm.rne_rows(nan, qd[:1], qdd[:1], row[None])
    assert np.isnan(row).any()                                # NaN in, NaN out: never a number


def test_the_arm_rne_refuses_a_model_that_is_not_a_chain_of_z_hinges():
    slide = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><joint type="slide" axis="0 0 1"/>'
        '<geom size=".1" mass="1"/></body></worldbody></mujoco>')
    tilted = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body><joint type="hinge" axis="1 0 0"/>'
        '<geom size=".1" mass="1"/></body></worldbody></mujoco>')
    for model in (slide, tilted):
        with pytest.raises(ValueError, match="hinge about z"):
            chain_table(model)
