"""The interaction modes on the exo6 twin with the simulated active patient (issue 18's
must-shows): assist-as-needed hands the work to the patient as capacity rises and lowers its
assistance for a patient who improves; transparent mode lets a capable patient move freely;
resist mode absorbs work; the ROM walls hold a patient aiming far past a narrow ROM."""

from __future__ import annotations

import numpy as np
import pytest

from interaction_runs import NARROW_ROM, InteractiveRig, rom_excursion_deg


@pytest.fixture(scope="module")
def rig():
    return InteractiveRig()


def test_assist_robot_work_share_falls_as_capacity_rises(rig):
    shares = {}
    for capacity in (0.0, 0.3, 0.6, 0.9):
        run = rig.run("elbow_lift", mode="assist", capacity=capacity, repetitions=2)
        assert run["status"] == "completed", run["stop_reason"]
        assert len(run["repetitions"]) == 2
        shares[capacity] = run["robot_work_fraction"]
    values = [shares[c] for c in sorted(shares)]
    assert all(a > b for a, b in zip(values, values[1:])), shares
    assert shares[0.0] >= 0.9 and shares[0.9] <= 0.5, shares


def _sessions(rig, capacities):
    assistance, levels, tracking = None, [], []
    moving = [rig.robot.joint_names.index(j) for j in ("shoulder_flexion", "elbow_flexion")]
    for capacity in capacities:
        run = rig.run("elbow_lift", mode="assist", capacity=float(capacity),
                      assistance=assistance)
        assert run["status"] == "completed", run["stop_reason"]
        levels.append(float(np.mean(np.asarray(run["repetitions"][0]["assistance"])[moving])))
        tracking.append(run["tracking_max_deg"])
        assistance = run["schedule"].assistance
    return levels, tracking


def test_assistance_halves_over_twenty_sessions_of_an_improving_patient(rig):
    improving, tracking = _sessions(rig, np.linspace(0.2, 0.9, 20))
    steady, _ = _sessions(rig, np.full(20, 0.2))
    assert improving[-1] <= 0.5 * improving[0], improving
    assert max(tracking) <= 5.0, tracking
    # the fall is the patient's improvement, not the forgetting alone
    assert improving[-1] < 0.8 * steady[-1], (improving, steady)


def test_transparent_mode_lets_a_capable_patient_move_freely(rig):
    run = rig.run("elbow_lift", mode="transparent", capacity=1.0)
    assert run["status"] == "completed", run["stop_reason"]
    assert run["interaction_torque_rms_nm"] <= 0.5
    assert run["robot_work_fraction"] < 0.05


def test_resist_mode_absorbs_work(rig):
    run = rig.run("elbow_lift", mode="resist", capacity=1.0)
    assert run["status"] == "completed", run["stop_reason"]
    assert run["robot_work_j"] < 0
    assert run["patient_work_j"] > 0


@pytest.mark.parametrize("mode", ["passive", "transparent", "assist", "resist"])
def test_a_patient_aiming_20_deg_past_a_narrow_rom_never_leaves_it_by_2_deg(rig, mode):
    run = rig.run("elbow_lift", mode=mode, capacity=1.0, overshoot_deg=20.0, rom=NARROW_ROM,
                  fit_fraction=0.9)
    assert run["samples"] > 1000
    assert rom_excursion_deg(run) <= 2.0
    if mode != "passive":           # the patient did push into the wall
        reached = run["rom_achieved_deg"]
        assert reached["elbow_flexion"][0] < 41.0 or reached["shoulder_flexion"][1] > 79.0


def test_interactive_blocks_run_the_tick_by_tick_run_sample_for_sample():
    runs = [InteractiveRig().run("elbow_flexion", mode="assist", capacity=0.5,
                                 overshoot_deg=10.0, rom=NARROW_ROM, duration_s=2.0,
                                 repetitions=2, hold_s=0.1, block_ticks=ticks)
            for ticks in (1, 1024)]
    tick, block = (r["recording"] for r in runs)
    assert tick.n == block.n > 2000
    for name in ("q", "qd", "tau_motor", "tau_interaction", "tau_patient"):
        np.testing.assert_array_equal(getattr(tick, name), getattr(block, name), err_msg=name)
    assert runs[0]["repetitions"] == runs[1]["repetitions"]


def test_rom_assessment_in_transparent_mode_proposes_the_patients_true_range_within_3_deg():
    from app.interaction.assessment import rom_proposal
    from app.trajectory import RomProfile
    true_range = {"elbow_flexion": (25.0, 90.0)}
    rig = InteractiveRig()
    run = rig.run("elbow_flexion", mode="transparent", capacity=1.0, fraction=1.0,
                  repetitions=1, hold_s=2.0, patient_range_deg=true_range)
    assert run["status"] == "completed", run["stop_reason"]
    proposal = rom_proposal(run["recording"], rig.robot, RomProfile.for_robot(rig.robot),
                            kind="active")
    elbow = proposal["rom"]["joints"]["elbow_flexion"]
    assert abs(elbow["min_deg"] - 25.0) <= 3.0 and abs(elbow["max_deg"] - 90.0) <= 3.0, elbow
    assert proposal["joints"]["elbow_flexion"]["assessed"]
    assert not proposal["joints"]["elbow_flexion"]["at_wall"]
    assert not proposal["joints"]["shoulder_flexion"]["assessed"]   # held still: unchanged
    assert RomProfile.from_document(rig.robot, proposal["rom"])     # a valid ROM version


def test_a_transparent_demonstration_becomes_a_custom_exercise_through_the_keyframe_pipeline(
        tmp_path):
    from app.interaction.teaching import exercise_from_demonstration
    from app.mocap.custom_exercise import template_from_record
    from app.storage import Storage
    from app.storage import custom_exercises, patients
    from app.trajectory import RomProfile, plan_exercise
    rig = InteractiveRig()
    run = rig.run("elbow_lift", mode="transparent", capacity=1.0)     # the patient leads
    assert run["status"] == "completed", run["stop_reason"]
    rom = RomProfile.for_robot(rig.robot)
    shown = exercise_from_demonstration(run["recording"], rig.robot, rom, name="my lift")
    # the demonstrated turning point is the elbow lift's p1 within the patient's tracking
    p1 = np.array([0.0, 90.0, 0.0, 30.0])
    far = max(shown.keyframes, key=lambda k: k["posture_deg"]["shoulder_flexion"])
    reached = np.array([far["posture_deg"][j] for j in rig.robot.joint_names[:4]])
    assert np.abs(reached - p1).max() <= 5.0, reached
    assert shown.plan.duration_s > 10.0
    storage = Storage(tmp_path / "console.db")
    storage.migrate()
    db = storage.connect()
    pid = patients.create_patient(db, {"mrn": "T-1", "name": "Teach", "side": "right"})["id"]
    saved = custom_exercises.create_custom_exercise(
        db, patient_id=pid, name="my lift", robot=rig.robot.id, source_kind="demonstration",
        source_name="transparent dry run", keyframes=shown.keyframes, created_by="t",
        captured=shown.captured)
    again = plan_exercise(rig.robot, template_from_record(saved), rom=rom)
    assert again.duration_s == pytest.approx(shown.plan.duration_s)


def test_the_twin_and_the_canopen_driver_implement_the_interaction_protocols(rig):
    from app.drives.driver import CanopenDriver
    from app.motion import InteractionBlockDriver, InteractionDriver
    assert isinstance(rig.twin, InteractionBlockDriver)
    for name in ("configure_interaction", "compensation", "command_interaction"):
        assert callable(getattr(CanopenDriver, name)), name
    assert not hasattr(CanopenDriver, "run_block_interaction")
    assert isinstance(rig.twin, InteractionDriver)
