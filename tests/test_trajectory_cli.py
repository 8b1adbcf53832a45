"""rehab plan and rehab exercises: JSON and CSV shapes, and exit 2 naming the bad field."""

import csv
import io
import json

import numpy as np
import pytest

from app.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_json_has_the_contract_shape(capsys):
    code, out, _ = run(capsys, "plan", "touch_abdomen_back", "--robot", "exo7", "--rate-hz", "50",
                       "--json")
    data = json.loads(out)
    assert code == 0
    n = len(data["t_s"])
    assert n == int(data["duration_s"] * 50) + 2          # every 20 ms, and the final instant
    assert data["t_s"][-1] == data["duration_s"] and data["t_s"][1] == pytest.approx(0.02)
    for key in ("q_deg", "qd_deg_s", "qdd_deg_s2", "anatomical_deg"):
        assert np.array(data[key]).shape == (n, 7), key
    assert data["joints"][3] == "elbow_flexion"
    assert data["validation"]["rate_hz"] == 1000.0
    assert data["validation"]["samples"] >= 1000 * data["duration_s"]
    assert data["adjustments"][0].startswith("time scaling")    # default caps stretch it
    assert data["rom"]["max_velocity_deg_s"] == pytest.approx(20.0)
    assert max(data["validation"]["peak_velocity_deg_s"]) <= 20.0 + 1e-6


def test_plan_csv_has_one_row_per_sample_and_named_columns(capsys):
    code, out, _ = run(capsys, "plan", "elbow_lift", "--robot", "exo6", "--rate-hz", "10",
                       "--format", "csv")
    rows = list(csv.reader(io.StringIO(out)))
    assert code == 0
    assert rows[0][:3] == ["t_s", "q_deg.shoulder_abduction", "q_deg.shoulder_flexion"]
    assert "anatomical_deg.wrist_flexion" in rows[0] and len(rows[0]) == 1 + 4 * 6
    assert len(rows) == 1 + 201
    assert float(rows[1][0]) == 0.0 and float(rows[-1][0]) == pytest.approx(20.0)
    assert float(rows[101][rows[0].index("q_deg.elbow_flexion")]) == pytest.approx(-30.0)


def test_plan_prints_a_readable_summary_by_default(capsys):
    code, out, _ = run(capsys, "plan", "elbow_flexion", "--robot", "exo6", "--rom",
                       "elbow_flexion", "10", "90", "--warm-up-cycles", "2", "--fit-fraction",
                       "0.9")
    assert code == 0
    assert out.startswith("elbow_flexion on exo6:") and "checked at 1000 Hz" in out
    assert "adjusted: warm-up: 10.0, 5.0 deg short" in out


def test_plan_starts_from_a_measured_pose(capsys):
    code, out, _ = run(capsys, "plan", "elbow_lift", "--robot", "exo6", "--json",
                       "--start-q-deg", "-90", "20", "0", "-60", "-90", "90")
    data = json.loads(out)
    assert code == 0 and data["q_deg"][0] == pytest.approx([-90, 20, 0, -60, -90, 90])
    assert data["keyframes"][0]["name"] == "start" and data["keyframes"][1]["name"] == "p0"


def test_exercises_lists_templates_with_parameters(capsys):
    code, out, _ = run(capsys, "exercises", "--robot", "exo6", "--json")
    data = json.loads(out)
    ids = [e["id"] for e in data["exercises"]]
    assert code == 0 and "elbow_lift" in ids and "hand_to_mouth" not in ids
    lift = data["exercises"][ids.index("elbow_lift")]
    assert {p["name"]: p["default"] for p in lift["parameters"]} == \
        {"duration_s": 20.0, "repetitions": 1, "hold_s": 0.0}
    code, out, _ = run(capsys, "exercises")
    assert code == 0 and "touch_abdomen_back" in out and "hand_to_mouth" in out


@pytest.mark.parametrize("argv, named", [
    (["plan", "juggling", "--robot", "exo6"], "exercise"),
    (["plan", "elbow_lift", "--robot", "exo6", "--duration-s", "-5"], "--duration-s"),
    (["plan", "elbow_lift", "--robot", "exo6", "--rom", "elbow_flexion", "90", "10"],
     "rom.elbow_flexion"),
    (["plan", "elbow_lift", "--robot", "exo6", "--rom", "elbow_flexion", "0", "130"],
     "rom.elbow_flexion.max_deg"),
    (["plan", "elbow_lift", "--robot", "exo6", "--rom", "elbow", "0", "90"], "rom.joints"),
    (["plan", "elbow_lift", "--robot", "exo6", "--rom", "elbow_flexion", "a", "90"],
     "--rom elbow_flexion"),
    (["plan", "elbow_lift", "--robot", "exo6", "--rate-hz", "0"], "--rate-hz"),
    (["plan", "elbow_lift", "--robot", "exo6", "--rate-hz", "1e6"], "rate_hz"),
    (["plan", "elbow_lift", "--robot", "exo9"], "robot"),
    (["plan", "elbow_lift", "--robot", "exo6", "--max-velocity-deg-s", "0"],
     "rom.max_velocity_deg_s"),
    (["plan", "elbow_lift", "--robot", "exo6", "--start-q-deg", "1", "2"], "--start-q-deg"),
    (["plan", "elbow_lift", "--robot", "exo6", "--fraction", "0.5"], "fraction"),
    (["plan", "elbow_lift", "--robot", "exo6", "--duration-s", "1e-300"],
     "duration_s: got 1e-300"),
    (["plan", "elbow_lift", "--robot", "exo6", "--duration-s", "600", "--repetitions", "200"],
     "repetitions: got 200"),
    (["plan", "elbow_lift", "--robot", "exo6", "--rom", "elbow_flexion", "40", "100"],
     "elbow_flexion reaches"),
])
def test_bad_input_exits_2_with_one_line_naming_it(capsys, argv, named):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert named in err and err.count("\n") == 1
