"""Robot model files: the paper's tables load as data; a malformed file is refused by name."""

import math
from pathlib import Path

import numpy as np
import pytest

from app.exceptions import ModelFileError, UnknownRobot
from app.kinematics import JOINT_ORDER, known_robots, load_robot
from app.kinematics.model import MODELS_DIR, parse_model


def test_both_robots_are_known_and_load():
    assert known_robots() == ["exo6", "exo7"]
    assert load_robot("exo6").dof == 6 and load_robot("exo7").dof == 7


def test_exo7_uses_the_papers_dh_table_exactly(exo7):
    table = [(0.135, 0, 90), (0, 0, -90), (0.364, 0, 90), (0, 0, 90), (0.360, 0, -90),
             (0, 0, -90), (0, 0.110, 0)]
    for link, (d, a, alpha_deg) in zip(exo7.model.links, table):
        assert (link.d, link.a) == pytest.approx((d, a), abs=1e-15)
        assert math.degrees(link.alpha) == pytest.approx(alpha_deg)


def test_joint_ids_follow_the_brief_order(robot):
    assert robot.joint_names == JOINT_ORDER[:robot.dof]


def test_every_joint_documents_where_its_limits_came_from(robot):
    assert all(len(j.limits_source) > 10 for j in robot.model.joints)


def test_patient_segment_lengths_replace_the_dh_lengths_that_follow_them(exo7):
    fitted = exo7.with_segments(upper_arm=0.30, forearm=0.27, hand=0.09)
    links = fitted.model.links
    assert (links[2].d, links[4].d, links[6].a) == (0.30, 0.27, 0.09)
    assert links[0].d == 0.135           # the shoulder height is the robot's, not the patient's
    assert exo7.model.links[2].d == 0.364  # the original is frozen


def test_unknown_robot_names_the_known_ones():
    with pytest.raises(UnknownRobot, match="exo6, exo7"):
        load_robot("exo9")
    with pytest.raises(UnknownRobot):
        load_robot("../models/exo6")


def _broken(tmp_path: Path, old: str, new: str) -> Path:
    text = (MODELS_DIR / "exo6.toml").read_text()
    assert old in text
    path = tmp_path / "broken.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize("old,new,field", [
    ('max_deg = 120.0', '', "joints[0].max_deg: missing"),
    ('alpha_deg = -90.0', 'alpha_deg = "-90"', "joints[0].alpha_deg: got '-90'; must be a number"),
    ('min_deg = 0.0', 'min_deg = nan', "joints[0].min_deg: got nan; must be finite"),
    ('max_deg = 120.0', 'max_deg = inf', "joints[0].max_deg: got inf; must be finite"),
    ('min_deg = 0.0\nmax_deg = 120.0', 'min_deg = 130.0\nmax_deg = 120.0',
     "joints[0].min_deg: min_deg 130.0 is above max_deg 120.0"),
    ('anatomical_sign = -1', 'anatomical_sign = 2', "joints[0].anatomical_sign"),
    ('anatomical_sign = -1', 'anatomical_sign = true', "joints[0].anatomical_sign"),
    ('id = "shoulder_flexion"', 'id = "shoulder_flex"', "joints[1].id"),
    ('d = "upper_arm"', 'd = "thigh"', "joints[2].d: got 'thigh'"),
    ('upper_arm = 0.30', 'upper_arm = -0.30', "segments.upper_arm"),
    ('side = "right"', 'side = "up"', "side"),
    ('stop_decel_deg_s2 = 240.0', '', "joints[0].stop_decel_deg_s2: missing"),
    ('stop_decel_deg_s2 = 240.0', 'stop_decel_deg_s2 = 400.0', "joints[0].stop_decel_deg_s2"),
    ('stop_decel_deg_s2 = 240.0', 'stop_decel_deg_s2 = 0.0', "joints[0].stop_decel_deg_s2"),
    ('emergency_decel_deg_s2 = 360.0', 'emergency_decel_deg_s2 = nan',
     "joints[0].emergency_decel_deg_s2: got nan"),
    ('emergency_category = 1', 'emergency_category = 2', "stops.emergency_category"),
    ('emergency_category = 1', '', "stops.emergency_category: missing"),
])
def test_a_malformed_model_file_is_refused_naming_file_and_field(tmp_path, old, new, field):
    path = _broken(tmp_path, old, new)
    with pytest.raises(ModelFileError) as error:
        parse_model(path)
    assert str(path) in str(error.value)
    assert field in str(error.value)


def test_a_file_that_is_not_toml_is_refused(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("id = [unclosed")
    with pytest.raises(ModelFileError, match="not valid TOML"):
        parse_model(path)


def test_a_table_outside_the_closed_form_family_is_refused(tmp_path):
    from app.kinematics import Robot
    path = _broken(tmp_path, 'alpha_deg = -90.0', 'alpha_deg = -60.0')
    with pytest.raises(ModelFileError, match=r"joints\[0\].alpha_deg: must be ±90"):
        Robot(parse_model(path))


def test_bad_patient_segment_is_refused(exo6):
    with pytest.raises(ModelFileError, match="segments.forearm"):
        exo6.with_segments(forearm=0.0)
    with pytest.raises(ModelFileError, match="segments.shin"):
        exo6.with_segments(shin=0.4)


def test_device_limits_in_joint_coordinates_follow_the_anatomical_mapping(exo6):
    lo, hi = np.degrees(exo6.q_limits)
    # abduction 0..120 with anatomical = -90 - q -> q in [-210, -90]; elbow = -q -> q in [-105, 0]
    assert (lo[0], hi[0]) == pytest.approx((-210, -90))
    assert (lo[3], hi[3]) == pytest.approx((-105, 0))
    assert not exo6.q_limits.flags.writeable


@pytest.mark.parametrize("kind", ["twin", "exercise"])
def test_twin_and_exercise_files_that_are_not_toml_are_refused_naming_the_file(tmp_path, kind):
    from app.exceptions import ExerciseFileError
    from app.trajectory.library import exercise_templates
    from app.twin.device import parse_device_parameters

    path = tmp_path / "exo6.toml"
    path.write_bytes(b"robot = [unclosed" if kind == "twin" else b"id = \xff\xfe")
    with pytest.raises(ExerciseFileError if kind == "exercise" else ModelFileError,
                       match=rf"{path.name}.*not valid TOML"):
        if kind == "twin":
            parse_device_parameters(path, ("a",) * 6)
        else:
            exercise_templates(tmp_path)
