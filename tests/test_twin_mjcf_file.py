"""The generated MJCF is a file MuJoCo (and its viewer) loads: write_twin_mjcf and rehab twin."""

import json

import mujoco
import numpy as np
import pytest

from app.cli import main
from app.twin import write_twin_mjcf


def test_the_written_file_loads(robot, tmp_path):
    path = write_twin_mjcf(tmp_path / f"{robot.id}.xml", robot, patient="spastic")
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.timestep == 1e-3
    assert model.nu == 3 * robot.dof and model.site("hand").id >= 0
    for segment in ("upper_arm", "forearm", "hand"):
        assert model.body(f"patient_{segment}").mass[0] > 0
    home = model.key("home").qpos
    assert np.all(home >= model.jnt_range[:, 0]) and np.all(home <= model.jnt_range[:, 1])


def test_joint_limits_friction_and_armature_come_from_the_device_file(exo6, tmp_path):
    model = mujoco.MjModel.from_xml_path(str(write_twin_mjcf(tmp_path / "t.xml", exo6)))
    elbow = model.joint("elbow_flexion").id
    assert model.jnt_actfrcrange[elbow] == pytest.approx([-25.0, 25.0])
    assert model.dof_frictionloss[elbow] == pytest.approx(0.3)
    assert model.dof_armature[elbow] == pytest.approx(1.0e-5 * 80.0 ** 2)


def test_rehab_twin_writes_the_file(tmp_path, capsys):
    out = tmp_path / "exo6_twin.xml"
    code = main(["twin", "exo6", "--out", str(out), "--body-mass-kg", "60",
                 "--forearm-m", "0.27", "--patient-model", "stiff", "--json"])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["path"] == str(out) and data["patient_model"] == "stiff"
    assert data["segment_masses_kg"]["forearm"] == pytest.approx(0.016 * 60)
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.geom("patient_forearm").size[1] == pytest.approx(0.27 / 2)


@pytest.mark.parametrize("argv, field", [
    (["--body-mass-kg", "-3"], "--body-mass-kg"),
    (["--patient-model", "floppy"], "--patient-model"),
    (["--body-mass-kg", "900"], "body_mass_kg"),
])
def test_bad_arguments_exit_2_naming_them(tmp_path, capsys, argv, field):
    assert main(["twin", "exo7", "--out", str(tmp_path / "x.xml"), *argv]) == 2
    assert field in capsys.readouterr().err


def test_an_output_in_a_missing_directory_is_refused(tmp_path, capsys):
    assert main(["twin", "exo7", "--out", str(tmp_path / "nowhere" / "x.xml")]) == 2
    assert "--out" in capsys.readouterr().err
