"""Spasm response: after a resistance stop has come to rest, an optional short back-off, away
from the resisted direction, inside the range, at a fraction of the cap; off by default."""

import csv
import json
import math

import numpy as np
import pytest

from app.cli import main
from app.control.braking import BackOff
from app.control.controller import Motion
from app.control.recording import PHASES
from app.control.rehearsal import rehearse
from app.exceptions import InvalidInput
from app.kinematics import load_robot
from app.safety import limits_for
from app.safety.interaction import interaction_limits_nm
from app.trajectory import RomProfile, plan_exercise
from app.twin import ArmWeight, TwinDriver

ROBOT = load_robot("exo6")
ROM = RomProfile.for_robot(ROBOT)
ELBOW = ROBOT.joint_names.index("elbow_flexion")
STOP, BACK = PHASES.index("stop"), PHASES.index("back_off")


def _spastic_lift(back_off):
    samples = plan_exercise(ROBOT, "elbow_lift", rom=ROM).sample(1000)
    limits = limits_for(ROBOT, ROM, interaction_max_nm=interaction_limits_nm(ROBOT.joint_names))
    twin = TwinDriver(ROBOT, patient="spastic", q0=samples.q[0])
    twin.enable()
    result = rehearse(twin, ROBOT, limits, Motion(samples.q, samples.qd, samples.qdd),
                      arm_weight=ArmWeight(ROBOT), back_off=back_off)
    return twin, limits, result


def test_after_a_spasm_stop_the_arm_backs_off_gently_when_asked():
    twin, limits, result = _spastic_lift(BackOff(distance_deg=5.0, speed_fraction=0.25))
    rec = result["recording"]
    assert result["event"]["kind"] == "interaction_torque"
    assert result["event"]["joint"] == "elbow_flexion"
    back = np.flatnonzero(rec.phase == BACK)
    stop = np.flatnonzero(rec.phase == STOP)
    assert len(back) > 100 and back[0] == stop[-1] + 1          # after the stop came to rest
    k_trip = stop[0]
    resisted = np.sign(rec.qd_cmd[k_trip - 1, ELBOW])           # the way the elbow was driven
    moved = rec.q_cmd[back[-1], ELBOW] - rec.q_cmd[back[0] - 1, ELBOW]
    assert np.sign(moved) == -resisted
    assert abs(math.degrees(moved)) == pytest.approx(5.0, abs=0.05)
    assert np.abs(rec.qd_cmd[back]).max() <= 0.25 * limits.qd_max[ELBOW] + 1e-9
    assert np.all((rec.q_cmd[back] >= limits.q_lo - 1e-12) & (rec.q_cmd[back] <= limits.q_hi + 1e-12))
    assert twin.powered                                          # held afterwards
    twin.close()


def test_without_a_back_off_the_arm_stays_where_the_spasm_stopped_it():
    twin, _, result = _spastic_lift(None)
    rec = result["recording"]
    assert result["event"]["kind"] == "interaction_torque"
    assert not (rec.phase == BACK).any()
    twin.close()


def test_rehab_simulate_backs_off_with_back_off_deg_and_records_the_phase(tmp_path, capsys):
    out = tmp_path / "spasm.csv"
    code = main(["simulate", "elbow_lift", "--robot", "exo6", "--patient-model", "spastic",
                 "--back-off-deg", "4", "--out-csv", str(out), "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["status"] == "aborted"
    with open(out, newline="") as f:
        phases = [row["phase"] for row in csv.DictReader(f)]
    assert "back_off" in phases and phases[-1] == "back_off"


@pytest.mark.parametrize("distance,fraction,field", [
    (0.0, 0.25, "distance_deg"), (25.0, 0.25, "distance_deg"), (float("nan"), 0.25, "distance_deg"),
    (5.0, 0.0, "speed_fraction"), (5.0, 1.5, "speed_fraction"),
])
def test_a_back_off_outside_its_bounds_is_refused_naming_the_field(distance, fraction, field):
    with pytest.raises(InvalidInput, match=field):
        BackOff(distance, fraction)


def test_rehab_simulate_refuses_a_back_off_too_long_with_exit_2(capsys):
    code = main(["simulate", "elbow_lift", "--robot", "exo6", "--back-off-deg", "40"])
    assert code == 2
    assert "--back-off-deg" in capsys.readouterr().err
