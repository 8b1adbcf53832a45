"""Torque modes for interaction control: cyclic synchronous torque (mode 10, 0x6071) and a
torque offset in CSP (0x60B2), on the real frames of the virtual bus; modes switch only at
rest, and enabling always starts in CSP."""

import numpy as np
import pytest

from app.control.driver import DriverFault
from app.drives import cia402
from tests.drives_rig import ELBOW, ELBOW_P0_DEG, in_fresh_process, rig


def _periods(driver, n):
    for _ in range(n):
        driver.sync()
    return driver.read()


@in_fresh_process
def test_cyclic_synchronous_torque_moves_the_joint_by_the_commanded_torque_and_switches_at_rest():
    with rig("exo6", q0_deg=ELBOW_P0_DEG) as (robot, driver, drives, _):
        start = driver.enable()
        driver.set_mode("cst")
        assert all(d.mode == cia402.CYCLIC_SYNCHRONOUS_TORQUE for d in drives)
        tau = np.zeros(robot.dof)
        tau[ELBOW] = 0.5                                    # N·m at the joint
        driver.command_torque(tau)
        state = _periods(driver, 50)
        assert state.fault is None, state.fault
        assert state.tau_motor[ELBOW] == pytest.approx(0.5, abs=0.02)      # measured torque
        assert state.qd[ELBOW] > np.radians(1)              # the elbow accelerates with it
        others = [j for j in range(robot.dof) if j != ELBOW]
        assert np.abs(state.q[others] - start.q[others]).max() < np.radians(0.01)
        with pytest.raises(DriverFault, match=r"only at rest .*node 4 \(elbow_flexion\) at"):
            driver.set_mode("csp")                          # moving: refused
        driver.disable()                                    # quick stop, from torque mode too
        _periods(driver, 100)
        assert drives[ELBOW].state is cia402.State.SWITCH_ON_DISABLED
        state = driver.enable()                             # back in CSP, holding
        assert all(d.mode == cia402.CYCLIC_SYNCHRONOUS_POSITION for d in drives)
        assert _periods(driver, 10).fault is None


@in_fresh_process
def test_a_torque_offset_in_csp_reaches_the_drive_and_the_position_loop_still_holds():
    with rig("exo6", q0_deg=ELBOW_P0_DEG) as (robot, driver, drives, _):
        start = driver.enable()
        offset = np.zeros(robot.dof)
        offset[ELBOW] = 0.4
        driver.set_torque_offset(offset)
        driver.hold()
        state = _periods(driver, 50)
        assert drives[ELBOW].torque_offset == driver.units.per_mille_from_tau(offset)[ELBOW] != 0
        moved = state.q[ELBOW] - start.q[ELBOW]
        assert 0 < moved < np.radians(0.5)                  # pushed its way, and held
        assert state.fault is None


@in_fresh_process
def test_interaction_commands_reach_the_drives_as_cst_torques_and_a_position_command_returns_to_csp():
    from app.motion.interaction import InteractionCommand, InteractionLaw
    with rig("exo6", q0_deg=ELBOW_P0_DEG) as (robot, driver, drives, _):
        start = driver.enable()
        wide = np.radians(30.0)
        law = InteractionLaw.for_range(start.q - wide, start.q + wide,
                                       torque_limit_nm=np.full(robot.dof, 10.0),
                                       friction_nm=np.zeros(robot.dof),
                                       viscous_nm_s_rad=np.zeros(robot.dof),
                                       wall_damping_nm_s_rad=np.zeros(robot.dof))
        driver.configure_interaction(law, inertia_kg_m2=np.full(robot.dof, 0.1))
        tau = np.zeros(robot.dof)
        tau[ELBOW] = 0.5
        driver.command_interaction(InteractionCommand.torque(start.q, tau))
        assert all(d.mode == cia402.CYCLIC_SYNCHRONOUS_TORQUE for d in drives), \
            [d.mode for d in drives]
        state = _periods(driver, 30)
        wanted = driver.units.per_mille_from_tau(tau)[ELBOW]
        assert drives[ELBOW].target_torque == wanted != 0, (drives[ELBOW].target_torque, wanted)
        assert state.qd[ELBOW] > 0 and state.fault is None, (state.qd, state.fault)
        # a stop: position set-points, held by the console's loop through CST torques (a drive
        # switches modes only at rest)
        for _ in range(200):
            driver.command(state.q, np.zeros(robot.dof))
            driver.sync()
        held = driver.read()
        assert held.fault is None, held.fault
        assert abs(held.qd[ELBOW]) < 0.5 * abs(state.qd[ELBOW]), (held.qd, state.qd)
        assert abs(held.q[ELBOW] - state.q[ELBOW]) < np.radians(3.0), (held.q, state.q)
        assert all(d.mode == cia402.CYCLIC_SYNCHRONOUS_TORQUE for d in drives), \
            [d.mode for d in drives]
