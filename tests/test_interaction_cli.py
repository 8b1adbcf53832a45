"""``rehab simulate --mode``: the interaction modes from the command line (CONTRACT.md keys) and
their bad input (exit 2, naming the option, the value and what is allowed)."""

from __future__ import annotations

import json

import pytest

from app.cli import main
from app.exceptions import InvalidInput
from app.interaction import ModeSettings

KEYS = {"robot_work_j", "robot_work_fraction", "interaction_torque_rms_nm", "assistance"}


def _simulate(capsys, *argv):
    code = main(["simulate", "elbow_lift", "--robot", "exo6", *argv, "--json"])
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_in_assist_mode_reports_the_robots_work_and_the_assistance(capsys):
    code, out, err = _simulate(capsys, "--mode", "assist", "--patient-model", "active",
                               "--patient-capacity", "0.5")
    assert code == 0, err
    data = json.loads(out)
    assert data["status"] == "completed" and data["mode"] == "assist"
    assert KEYS <= set(data)
    assert 0.2 < data["robot_work_fraction"] < 0.9 and data["robot_work_j"] > 0
    assert data["assistance"] == pytest.approx(1.0)        # one repetition: the initial level
    assert data["patient_capacity"] == 0.5


def test_simulate_in_resist_mode_has_the_robot_absorb_work(capsys):
    code, out, err = _simulate(capsys, "--mode", "resist", "--patient-model", "active")
    assert code == 0, err
    assert json.loads(out)["robot_work_j"] < 0


@pytest.mark.parametrize("argv, named", [
    (["--mode", "dance"], "--mode"),
    (["--mode", "assist", "--patient-model", "active", "--patient-capacity", "1.5"],
     "patient_capacity"),
    (["--patient-capacity", "0.5"], "--patient-capacity"),
    (["--mode", "assist", "--assist-max", "2"], "assist_max"),
    (["--mode", "resist", "--resist-damping-nm-s-rad", "40"], "resist_damping_nm_s_rad"),
    (["--mode", "assist", "--driver", "canopen"], "--mode"),
    (["--mode", "assist", "--fault", "following_error"], "--fault"),   # a CANopen drive's
    (["--mode", "assist", "--assist-wait-max-s", "-1"], "wait_max_s"),
    (["--mode", "assist", "--assist-wait-band-deg", "0"], "wait_band_deg"),
])
def test_bad_interaction_options_exit_2_naming_them(capsys, argv, named):
    code, out, err = _simulate(capsys, *argv)
    assert code == 2 and named in err, err


def test_mode_settings_refuse_bad_values_naming_the_field():
    with pytest.raises(InvalidInput, match="forgetting_factor"):
        ModeSettings(mode="assist", forgetting_factor=1.5)
    with pytest.raises(InvalidInput, match="assist_initial"):
        ModeSettings(mode="assist", assist_max=0.5, assist_initial=0.8)
    with pytest.raises(InvalidInput, match="interaction.stiffness"):
        ModeSettings.from_dict({"mode": "assist", "stiffness": 3})
    assert ModeSettings.from_dict(ModeSettings(mode="resist").to_dict()).mode == "resist"


def test_simulate_assesses_the_rom_and_teaches_an_exercise_in_transparent_mode(capsys):
    code = main(["simulate", "elbow_flexion", "--robot", "exo6", "--mode", "transparent",
                 "--patient-model", "active", "--patient-range", "elbow_flexion", "25", "90",
                 "--fraction", "1", "--repetitions", "1", "--hold-s", "2",
                 "--assess-rom", "active", "--teach", "my reach", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    data = json.loads(out)
    proposed = data["rom_proposal"]["rom"]["joints"]["elbow_flexion"]
    assert abs(proposed["min_deg"] - 25) <= 3 and abs(proposed["max_deg"] - 90) <= 3
    assert data["rom_proposal"]["kind"] == "active"
    assert len(data["demonstration"]["keyframes"]) >= 3
    assert data["demonstration"]["planned_duration_s"] > 5


def test_assessment_outside_transparent_mode_exits_2_naming_it(capsys):
    code, out, err = _simulate(capsys, "--mode", "assist", "--assess-rom", "active")
    assert code == 2 and "--assess-rom" in err
