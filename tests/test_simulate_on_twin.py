"""The dry run: the real controller and supervisor on the MuJoCo twin (``rehab simulate``)."""

import json

import numpy as np
import pytest

from app.cli import main
from app.control.controller import Motion
from app.control.fault_injection import Fault, FaultInjection
from app.control.rehearsal import rehearse
from app.kinematics import load_robot
from app.safety import limits_for
from app.safety.interaction import interaction_limits_nm
from app.trajectory import RomProfile, plan_exercise
from app.twin import ArmWeight, TwinDriver


def simulate(capsys, *argv):
    code = main(["simulate", *argv, "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)


def test_the_relaxed_arm_tracks_the_elbow_lift_within_1_deg_rms_and_2_deg_max(capsys):
    result = simulate(capsys, "elbow_lift", "--robot", "exo6", "--repetitions", "1")
    assert result["status"] == "completed" and result["stop_reason"] is None
    assert result["tracking_rms_deg"] <= 1.0 and result["tracking_max_deg"] <= 2.0
    assert result["samples"] == 20001                     # 20 s at 1 kHz
    assert 0 < result["max_torque_nm"] <= max(result["torque_limits_nm"].values())
    assert set(result) >= {"status", "tracking_rms_deg", "tracking_max_deg", "max_torque_nm",
                           "realtime_factor", "samples", "stop_reason"}


def test_the_default_spastic_arm_trips_the_interaction_stop_and_the_arm_holds_inside(capsys):
    robot = load_robot("exo6")
    rom = RomProfile.for_robot(robot)
    plan = plan_exercise(robot, "elbow_lift", rom=rom)
    samples = plan.sample(1000)
    limits = limits_for(robot, rom, interaction_max_nm=interaction_limits_nm(robot.joint_names))
    twin = TwinDriver(robot, patient="spastic", q0=samples.q[0])
    twin.enable()
    result = rehearse(twin, robot, limits, Motion(samples.q, samples.qd, samples.qdd),
                      arm_weight=ArmWeight(robot))
    assert result["status"] == "aborted"
    assert result["event"]["kind"] == "interaction_torque"
    assert result["event"]["joint"] == "elbow_flexion"
    assert "elbow_flexion resistance" in result["stop_reason"]
    rec = result["recording"]
    assert (rec.phase == 2).any()                           # a protective stop ran
    for _ in range(500):                                     # held: half a second later
        twin.sync()
    q = twin.read().q
    assert np.all(q >= limits.q_lo - limits.margin) and np.all(q <= limits.q_hi + limits.margin)
    assert abs(q[3] - rec.q_cmd[-1][3]) < np.radians(1.0)
    twin.close()


@pytest.mark.parametrize("body_mass_kg", [50.0, 150.0])
def test_the_resistance_limit_holds_for_light_and_heavy_arms(body_mass_kg):
    """A relaxed arm's weight is not resistance: a 150 kg patient's relaxed shoulder carries
    27 N·m in shoulder flexion, far over the 10 N·m limit, and the run completes; a spastic
    elbow still trips, at either body mass."""
    robot = load_robot("exo7")
    rom = RomProfile.for_robot(robot)
    limits = limits_for(robot, rom, interaction_max_nm=interaction_limits_nm(robot.joint_names))
    weight = ArmWeight(robot, body_mass_kg=body_mass_kg)
    outcomes = {}
    for exercise, patient in (("shoulder_flexion", "relaxed"), ("elbow_lift", "spastic")):
        samples = plan_exercise(robot, exercise, rom=rom).sample(1000)
        twin = TwinDriver(robot, patient=patient, body_mass_kg=body_mass_kg, q0=samples.q[0])
        twin.enable()
        outcomes[patient] = rehearse(twin, robot, limits,
                                     Motion(samples.q, samples.qd, samples.qdd),
                                     arm_weight=weight)
        twin.close()
    relaxed, spastic = outcomes["relaxed"], outcomes["spastic"]
    assert relaxed["status"] == "completed"
    shoulder = relaxed["max_interaction_by_joint_nm"]["shoulder_flexion"]
    assert shoulder > 10.0 * (body_mass_kg / 75.0)          # the arm's weight, not resistance
    assert spastic["status"] == "aborted"
    assert (spastic["event"]["kind"], spastic["event"]["joint"]) == ("interaction_torque",
                                                                     "elbow_flexion")


@pytest.mark.parametrize("fault,kind,within_s", [
    ("frozen_encoder", "frozen_encoder", 0.052),
    ("torque_spike", "interaction_torque", 0.002),
    ("driver_fault", "driver_fault", 0.002),
    ("heartbeat", "heartbeat", 0.202),
])
def test_each_fault_on_the_twin_ends_in_a_protective_stop_in_time(capsys, fault, kind, within_s):
    result = simulate(capsys, "elbow_lift", "--robot", "exo6", "--repetitions", "1",
                      "--fault", fault, "--fault-at-s", "3.0")
    assert result["status"] == "aborted" and result["event"]["kind"] == kind
    assert -1e-9 <= result["event"]["t_s"] - 3.0 <= within_s


def test_a_driver_fault_removes_power_and_nothing_resumes_without_the_explicit_call():
    robot = load_robot("exo6")
    rom = RomProfile.for_robot(robot)
    samples = plan_exercise(robot, "elbow_lift", rom=rom).sample(1000)
    limits = limits_for(robot, rom, interaction_max_nm=interaction_limits_nm(robot.joint_names))
    twin = FaultInjection(TwinDriver(robot, q0=samples.q[0]), Fault("driver_fault", at_s=2.0))
    twin.enable()
    motion = Motion(samples.q, samples.qd, samples.qdd)
    first = rehearse(twin, robot, limits, motion)
    assert first["status"] == "aborted" and first["event"]["kind"] == "driver_fault"
    again = rehearse(twin, robot, limits, motion)             # a new run meets the latched fault
    assert again["status"] == "refused" and "driver fault" in again["stop_reason"]
    twin.close()


def test_a_prescription_outside_the_rom_is_never_started(capsys):
    code = main(["simulate", "elbow_lift", "--robot", "exo6", "--rom", "elbow_flexion", "0", "60",
                 "--json"])
    _, err = capsys.readouterr()
    assert code == 2 and "elbow_flexion reaches" in err
