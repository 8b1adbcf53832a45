"""Motion capture import: generated recordings of the arm model (known joint trajectories, noise,
gaps, a subject prefix) written as C3D (ezc3d) and Qualisys TSV, imported back."""

from __future__ import annotations

import json
from functools import lru_cache

import numpy as np
import pytest

from app.cli import main
from app.exceptions import InvalidInput, RomViolation
from app.kinematics import load_robot
from app.mocap import (import_motion, suggest_marker_map, synthetic_recording,
                       touch_abdomen_back_q, write_c3d, write_qualisys_tsv)
from app.trajectory import RomProfile

WRITERS = {"c3d": write_c3d, "tsv": write_qualisys_tsv}


@lru_cache(maxsize=4)
def _truth(robot_id: str) -> np.ndarray:
    return touch_abdomen_back_q(load_robot(robot_id))


def _recording(tmp_path, robot_id, fmt, *, gaps=(("elbow_lateral", 5.0, 0.3),
                                                  ("wrist_ulnar", 11.0, 0.3)), noise_m=0.0005):
    robot = load_robot(robot_id)
    synthetic = synthetic_recording(robot, _truth(robot_id), 100.0, prefix="Subject:",
                                    noise_m=noise_m, gaps=gaps)
    path = tmp_path / f"capture.{fmt}"
    WRITERS[fmt](synthetic.recording, path)
    return robot, synthetic, path


@pytest.mark.parametrize("robot_id", ["exo6", "exo7"])
@pytest.mark.parametrize("fmt", ["c3d", "tsv"])
def test_import_recovers_the_joint_angles_within_2_deg_rms(tmp_path, robot_id, fmt):
    robot, synthetic, path = _recording(tmp_path, robot_id, fmt)
    result = import_motion(path, robot, synthetic.marker_map)
    truth_deg = np.degrees(robot.anatomical_from_q(synthetic.q))
    rms = np.sqrt(np.mean((result.anatomical_deg - truth_deg) ** 2, axis=0))
    assert np.all(rms < 2.0), dict(zip(robot.joint_names, rms.round(2)))
    assert result.angles.reached.all()
    filled = {g.label: g for g in result.gaps}
    assert filled["Subject:EL"].frames_filled == 30 and filled["Subject:EL"].longest_s == 0.3
    assert filled["Subject:US"].frames_filled == 30
    segments = result.angles.segments_m
    assert abs(segments["upper_arm"] - robot.model.segments_m["upper_arm"]) < 0.01
    assert abs(segments["forearm"] - robot.model.segments_m["forearm"]) < 0.005


def test_a_gap_longer_than_the_limit_is_refused_naming_the_marker(tmp_path):
    robot, synthetic, path = _recording(tmp_path, "exo7", "tsv",
                                        gaps=(("wrist_radial", 4.0, 0.5),))
    with pytest.raises(InvalidInput, match="Subject:RS") as refusal:
        import_motion(path, robot, synthetic.marker_map)
    assert "0.3 s" in refusal.value.allowed


def test_a_marker_map_with_a_label_not_in_the_file_is_exit_2_naming_it(tmp_path, capsys):
    robot, synthetic, path = _recording(tmp_path, "exo7", "c3d")
    args = [f"{role}={label}" for role, label in synthetic.marker_map.items()]
    args[0] = "sternum=IJ"                               # the label without its subject prefix
    code = main(["mocap", "import", str(path), "--robot", "exo7", "--json"]
                + [x for a in args for x in ("--marker", a)])
    assert code == 2
    err = capsys.readouterr().err
    assert "'IJ'" in err and "marker.sternum" in err and "Subject:IJ" in err


def test_a_capture_beyond_the_rom_is_refused_naming_joint_time_and_angle(tmp_path):
    robot, synthetic, path = _recording(tmp_path, "exo7", "c3d")
    rom = RomProfile.for_robot(robot, {"shoulder_abduction": (0, 60)})
    with pytest.raises(RomViolation) as refusal:
        import_motion(path, robot, synthetic.marker_map, rom=rom)
    assert refusal.value.field == "shoulder_abduction"
    assert refusal.value.value > 60 and refusal.value.t_s is not None and refusal.value.t_s > 0
    assert "fit" in str(refusal.value)


def test_with_a_fit_fraction_the_capture_is_fitted_reported_and_every_sample_stays_in_the_rom(
        tmp_path):
    robot, synthetic, path = _recording(tmp_path, "exo7", "c3d")
    rom = RomProfile.for_robot(robot, {"shoulder_abduction": (0, 60)})
    result = import_motion(path, robot, synthetic.marker_map, rom=rom, fit_fraction=0.9)
    assert [c.joint for c in result.plan.fit] == ["shoulder_abduction"]
    assert any(a.startswith("fit: shoulder_abduction") for a in result.plan.adjustments)
    samples = result.plan.sample(1000.0)
    anatomical = np.degrees(result.robot.anatomical_from_q(samples.q))
    assert anatomical[:, 0].max() <= 60 + 1e-6 and anatomical[:, 0].min() >= -1e-6
    assert np.all(anatomical >= rom.lo_deg - 1e-6) and np.all(anatomical <= rom.hi_deg + 1e-6)


def test_touch_abdomen_and_back_imports_end_to_end_through_the_cli(tmp_path, capsys):
    robot, synthetic, path = _recording(tmp_path, "exo6", "tsv")
    code = main(["mocap", "import", str(path), "--robot", "exo6", "--json"]
                + [x for r, label in synthetic.marker_map.items()
                   for x in ("--marker", f"{r}={label}")])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["joints"] == list(robot.joint_names)
    assert len(data["captured"]["t_s"]) == len(synthetic.q) == len(data["captured"]["anatomical_deg"])
    assert set(data["segments_m"]) >= {"upper_arm", "forearm"}
    assert len(data["exercise"]["keyframes"]) >= 6          # three cycles' rests and reversals
    assert data["plan"]["exercise"] == "captured" and data["plan"]["robot"] == "exo6"
    assert data["plan"]["validation"]["rate_hz"] == 1000.0


def test_a_marker_map_is_suggested_from_common_label_sets():
    isb = suggest_marker_map(["Subject:IJ", "Subject:PX", "Subject:C7", "Subject:T8",
                              "Subject:AC", "Subject:EL", "Subject:EM", "Subject:RS",
                              "Subject:US"])
    assert isb["sternum"] == "Subject:IJ" and isb["wrist_ulnar"] == "Subject:US"
    short = suggest_marker_map(["STER", "XIPH", "C7", "T8", "ACRO", "EPICl", "EPICm", "STYLr",
                                "STYLu"])
    assert short == {"sternum": "STER", "xiphoid": "XIPH", "c7": "C7", "t8": "T8",
                     "acromion": "ACRO", "elbow_lateral": "EPICl", "elbow_medial": "EPICm",
                     "wrist_radial": "STYLr", "wrist_ulnar": "STYLu"}
    pig = suggest_marker_map(["CLAV", "STRN", "C7", "T10", "RSHO", "RELB", "RWRA", "RWRB",
                              "RFIN", "LSHO", "LWRA"])
    assert pig["acromion"] == "RSHO" and pig["wrist_radial"] == "RWRA" and pig["hand"] == "RFIN"
