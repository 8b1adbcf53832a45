"""Site files: the shipped ones load and match their robots; a bad one is refused with the file,
the field and what is allowed."""

import math
import re

import pytest

from app.drives import SiteFileError, load_site
from app.drives.site import DRIVES_DIR, interpolation_period
from app.kinematics import load_robot


@pytest.mark.parametrize("robot_id", ["exo6", "exo7"])
def test_the_shipped_site_files_load_for_their_robots(robot_id):
    robot = load_robot(robot_id)
    site = load_site(robot)
    assert [j.joint for j in site.joints] == list(robot.joint_names)
    assert site.node_ids == tuple(range(1, robot.dof + 1))
    assert site.period_s == pytest.approx(0.004)
    assert site.eds_path.name == "cia402_servo.eds" and site.eds_path.is_file()
    assert site.quick_stop_decel == pytest.approx(math.radians(360))
    assert {j.encoder for j in site.joints} == {"incremental"}      # the shipped motors'
    assert [j.joint for j in site.joints if not j.brake] == [
        j for j in robot.joint_names if j.startswith("wrist_")]


def test_the_drives_quick_stop_ramp_is_the_emergency_stops_deceleration():
    for robot_id in ("exo6", "exo7"):
        robot = load_robot(robot_id)
        decel = {j.emergency_decel_deg_s2 for j in robot.model.joints}
        assert decel == {math.degrees(load_site(robot).quick_stop_decel)}, robot_id


def _write(tmp_path, robot_id="exo6", edit=lambda text: text):
    text = (DRIVES_DIR / f"{robot_id}.toml").read_text(encoding="utf-8")
    path = tmp_path / f"{robot_id}.toml"
    path.write_text(edit(text), encoding="utf-8")
    (tmp_path / "cia402_servo.eds").write_text(
        (DRIVES_DIR / "cia402_servo.eds").read_text(encoding="utf-8"), encoding="utf-8")
    return path


def _sub(pattern, replacement, count=1):
    return lambda text: re.sub(pattern, replacement, text, count=count, flags=re.M)


@pytest.mark.parametrize("edit,field,says", [
    (_sub(r"^node_id = 4$", "node_id = 2"), "joints[3].node_id", "already shoulder_flexion"),
    (_sub(r"^node_id = 1$", "node_id = 127"), "joints[0].node_id", "the console"),
    (_sub(r"^node_id = 1$", "node_id = 0"), "joints[0].node_id", "integer in 1..127"),
    (_sub(r'^id = "elbow_flexion"$', 'id = "elbow"'), "joints[3].id", "'elbow_flexion'"),
    (_sub(r"^direction = 1$", "direction = 2"), "joints[1].direction", "1 or -1"),
    (_sub(r"^gear_ratio = 160$", "gear_ratio = 0"), "joints[0].gear_ratio", "> 0"),
    (_sub(r"^counts_per_rev = .*$", ""), "joints[0].counts_per_rev", "missing"),
    (_sub(r"^sync_rate_hz = 250", "sync_rate_hz = 300"), "sync_rate_hz", "0x60C2"),
    (_sub(r"^bitrate = .*$", "bitrate = 300000"), "bitrate", "one of"),
    (_sub(r"^drive_heartbeat_timeout_ms = 50", "drive_heartbeat_timeout_ms = 10"),
     "drive_heartbeat_timeout_ms", "longer than drive_heartbeat_ms"),
    (_sub(r'^eds = .*$', 'eds = "nowhere.eds"'), "eds", "no file"),
    (_sub(r'^robot = "exo6"', 'robot = "exo7"'), "robot", "for robot 'exo6'"),
    (lambda t: "sync_rate = 100\n" + t, "sync_rate", "unknown field"),
    (_sub(r'^encoder = "incremental"$', 'encoder = "optical"'), "joints[0].encoder",
     "one of absolute, incremental"),
    (_sub(r"^brake = true$", 'brake = "yes"'), "joints[0].brake", "true or false"),
    (_sub(r"^following_error_window_deg = .*$", "following_error_window_deg = 0"),
     "following_error_window_deg", "in 0.01..90"),
    (_sub(r"^sync_echo_timeout_ms = .*$", "sync_echo_timeout_ms = 4"),
     "sync_echo_timeout_ms", "in 8..100"),           # under two periods
    (_sub(r"^sync_echo_timeout_ms = .*$", "sync_echo_timeout_ms = 500"),
     "sync_echo_timeout_ms", "in 8..100"),           # beyond the drives' own
    (lambda t: t.split("[[joints]]")[0] + "[[joints]]" + t.split("[[joints]]")[1], "joints",
     "one [[joints]] table per joint"),
    (lambda t: t.replace("bitrate = 1000000", "bitrate = 1000000\n[[joints"), "(file)",
     "not valid TOML"),
])
def test_a_bad_site_file_is_refused_naming_the_file_and_the_field(tmp_path, edit, field, says):
    path = _write(tmp_path, edit=edit)
    with pytest.raises(SiteFileError) as refused:
        load_site(load_robot("exo6"), path)
    assert refused.value.path == str(path) and refused.value.field == field
    assert says in str(refused.value) and str(refused.value).startswith(f"{path}: {field}: ")


def test_a_robot_without_a_site_file_is_told_where_it_goes(tmp_path):
    with pytest.raises(SiteFileError, match="no site file for robot 'exo6'"):
        load_site(load_robot("exo6"), tmp_path / "exo6.toml")


@pytest.mark.parametrize("period_s,word", [(0.004, (4, -3)), (0.001, (1, -3)),
                                           (0.0025, (25, -4)), (0.0002, (2, -4))])
def test_the_interpolation_period_word(period_s, word):
    assert interpolation_period(period_s) == word
