"""A clinician Stop on the exo7 twin, measured on the samples the real `rehab simulate` writes.

From the default 20°/s cap every joint is measured at rest within 0.15 s and 1.5° of the request,
whatever the patient's acceleration cap (40 and 1°/s²): the stop brakes at the device's stop
deceleration (the model file), not at the comfort cap (which took 0.5 s and 5° at 40°/s², 10.5 s
and 55° at 1°/s²)."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from app.control.braking import REST_SPEED

REST_SPEED_DEG_S = np.degrees(REST_SPEED)
PERIOD_S = 0.001
# Request times: the speed there (deg/s) is near the top each cap allows on this exercise
# (20°/s at 40°/s²; the 180° stroke never gets past 10.5°/s at 1°/s²).
RUNS = [(40.0, 4.0), (40.0, 18.0), (40.0, 32.0), (1.0, 12.0), (1.0, 39.0)]


@pytest.fixture(scope="module")
def stops(tmp_path_factory):
    """Every run of RUNS at once (the real CLI, one process each): {(cap, T): (json, csv rows)}."""
    tmp = tmp_path_factory.mktemp("stops")
    procs = {}
    for cap, t in RUNS:
        out = tmp / f"cap{cap:g}-t{t:g}.csv"
        procs[cap, t] = out, subprocess.Popen(
            [sys.executable, "-m", "app", "simulate", "shoulder_flexion", "--robot", "exo7",
             "--fraction", "1", "--max-acceleration-deg-s2", str(cap), "--stop-at-s", str(t),
             "--out-csv", str(out), "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True)
    results = {}
    for key, (out, proc) in procs.items():
        stdout, stderr = proc.communicate(timeout=120)
        assert proc.returncode == 0, stderr
        with open(out, newline="") as f:
            results[key] = json.loads(stdout), list(csv.DictReader(f))
    return results


def _columns(rows, prefix):
    names = [k for k in rows[0] if k.startswith(prefix + ".")]
    return names, np.array([[float(r[k]) for k in names] for r in rows])


@pytest.mark.parametrize("cap,t_stop", RUNS)
def test_a_stop_brings_every_joint_to_rest_within_0_15_s_and_1_5_deg_whatever_the_cap(
        stops, cap, t_stop):
    data, rows = stops[cap, t_stop]
    assert data["status"] == "stopped" and "clinician Stop" in data["stop_reason"]
    t = np.array([float(r["t_s"]) for r in rows])
    phase = np.array([r["phase"] for r in rows])
    _, q = _columns(rows, "q_deg")
    stop = np.flatnonzero(phase == "stop")
    assert t[stop[0]] == pytest.approx(t_stop, abs=PERIOD_S / 2)    # braking from that tick
    assert np.all(np.diff(t) == pytest.approx(PERIOD_S))             # one row every tick
    k0 = stop[0]
    speed_before = np.abs(q[k0] - q[k0 - 1]).max() / PERIOD_S
    assert speed_before > (15.0 if cap == 40.0 else 7.0)             # it was moving fast
    # Measured rest: from some tick on, no joint moves faster than REST_SPEED (finite
    # differences of the recorded angles), and the recording shows it resting 40 ms or more.
    qs, ts = q[k0:], t[k0:]
    speed = np.abs(np.diff(qs, axis=0)).max(axis=1) / PERIOD_S
    moving = np.flatnonzero(speed > REST_SPEED_DEG_S * 1.02)
    rest_at = ts[moving[-1] + 1] if len(moving) else ts[0]
    assert rest_at - t_stop <= 0.15
    assert ts[-1] - rest_at >= 0.04
    travel = np.abs(qs - qs[0]).max()
    assert travel <= 1.5
    # The JSON says the same as the samples.
    assert data["stop_time_s"] == pytest.approx(rest_at - t_stop, abs=0.015)
    assert data["stop_distance_deg"] == pytest.approx(travel, abs=1e-6)
    assert data["power_off_t_s"] is None and data["emergency_stop"] is False


@pytest.mark.parametrize("cap,t_stop", RUNS)
def test_a_stop_never_reverses_a_joint_nor_leaves_its_range(stops, cap, t_stop):
    data, rows = stops[cap, t_stop]
    phase = np.array([r["phase"] for r in rows])
    names, q_cmd = _columns(rows, "q_cmd_deg")
    stop = np.flatnonzero(phase == "stop")
    step = np.diff(q_cmd[stop[0] - 1:], axis=0)             # from the last motion set-point
    direction = np.sign(step[0])
    moving = np.abs(step[0]) > 1e-9
    assert moving.any()
    assert np.all(step[:, moving] * direction[moving] >= -1e-9)
    _, anatomical = _columns(rows, "anatomical_deg")
    flexion = names.index("q_cmd_deg.shoulder_flexion")
    assert np.all((anatomical[:, flexion] >= -2.0) & (anatomical[:, flexion] <= 182.0))


def test_the_csv_has_the_contract_columns(stops):
    _, rows = stops[RUNS[0]]
    joints = ["shoulder_abduction", "shoulder_flexion", "shoulder_rotation", "elbow_flexion",
              "forearm_rotation", "wrist_flexion", "wrist_deviation"]
    expected = ["t_s", "phase"] + [f"{name}.{j}" for name in ("q_deg", "q_cmd_deg",
                                                              "anatomical_deg",
                                                              "tau_interaction_nm")
                                   for j in joints]
    assert list(rows[0]) == expected
    assert {r["phase"] for r in rows} == {"motion", "stop"}
