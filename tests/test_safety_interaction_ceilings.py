"""Resistance thresholds have per-joint ceilings everywhere (library, CLI, API): one number meant
for the shoulder never becomes the wrist's threshold, and a refusal names the joint."""


import numpy as np
import pytest

from app.cli import main
from app.exceptions import InvalidInput
from app.kinematics import load_robot
from app.safety import limits_for
from app.safety.interaction import (DEFAULT_INTERACTION_MAX_NM, INTERACTION_CEILING_NM,
                                    interaction_limits_nm)
from app.trajectory.rom import RomProfile

EXO7 = load_robot("exo7")


def test_one_number_of_100_nm_does_not_lift_the_wrist_it_is_refused_naming_a_joint():
    with pytest.raises(InvalidInput, match=r"interaction_max_nm\.shoulder_abduction.*<= 20"):
        interaction_limits_nm(EXO7.joint_names, 100.0)
    with pytest.raises(InvalidInput, match=r"interaction_max_nm\.forearm_rotation.*<= 6"):
        interaction_limits_nm(EXO7.joint_names, 7.0)


def test_a_mapping_raises_one_joint_within_its_ceiling_and_keeps_the_other_defaults():
    got = dict(zip(EXO7.joint_names, interaction_limits_nm(EXO7.joint_names,
                                                           {"shoulder_flexion": 20.0})))
    assert got == {**DEFAULT_INTERACTION_MAX_NM, "shoulder_flexion": 20.0}
    with pytest.raises(InvalidInput, match=r"interaction_max_nm\.wrist_flexion"):
        interaction_limits_nm(EXO7.joint_names, {"wrist_flexion": 6.5})


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), True, "5",
                                 [1.0, 2.0]])
def test_thresholds_that_are_not_positive_finite_numbers_are_refused(bad):
    with pytest.raises(InvalidInput, match="interaction_max_nm"):
        interaction_limits_nm(EXO7.joint_names, bad)


def test_python_callers_of_limits_for_meet_the_same_ceilings():
    rom = RomProfile.for_robot(EXO7)
    with pytest.raises(InvalidInput, match=r"interaction_max_nm\.elbow_flexion.*<= 8"):
        limits_for(EXO7, rom, interaction_max_nm=np.full(EXO7.dof, 10.0))
    limits = limits_for(EXO7, rom, interaction_max_nm=list(INTERACTION_CEILING_NM.values()))
    assert limits.interaction_max.tolist() == list(INTERACTION_CEILING_NM.values())


def test_rehab_simulate_refuses_a_threshold_above_a_ceiling_with_exit_2(capsys):
    code = main(["simulate", "elbow_lift", "--robot", "exo6", "--interaction-max-nm", "100",
                 "--json"])
    assert code == 2
    assert "interaction_max_nm.shoulder_abduction" in capsys.readouterr().err
