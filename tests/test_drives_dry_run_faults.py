"""``rehab simulate --driver canopen --fault KIND --fault-at-s T``: each drive fault of the dry
run is a real fault of the simulated bus or drives, and the JSON's ``stop_reason`` names its
cause; on the twin these kinds are a usage error."""

import csv
import json
import re
import subprocess
import sys

import pytest

SIMULATE = [sys.executable, "-m", "app", "simulate", "elbow_flexion", "--robot", "exo6",
            "--duration-s", "2", "--repetitions", "1", "--json"]


def _run(*argv, expect_exit: int = 0) -> dict | str:
    proc = subprocess.run([*SIMULATE, *argv], capture_output=True, text=True, timeout=120)
    assert proc.returncode == expect_exit, proc.stderr
    return json.loads(proc.stdout) if expect_exit == 0 else proc.stderr


@pytest.mark.parametrize("kind,status,reason", [
    ("can_send_error", "aborted", r"^driver fault: CAN transmit failed on .*injected bus error"),
    ("following_error", "aborted",
     r"^driver fault: node 4 \(elbow_flexion\): EMCY 0x8611 \(following error\)"),
    ("drive_enabled_at_start", "refused",
     r"^node 1 \(shoulder_abduction\): found operation enabled at start-up .*start-up refused"),
    ("unhomed", "refused", r"^node 1 \(shoulder_abduction\), .*incremental encoder not "
     r"referenced \(unhomed\)"),
])
def test_simulate_canopen_fault_kinds_name_their_cause_in_stop_reason(kind, status, reason,
                                                                     tmp_path):
    out_csv = tmp_path / "run.csv"
    result = _run("--driver", "canopen", "--fault", kind, "--fault-at-s", "0.5",
                  "--out-csv", str(out_csv))
    assert result["status"] == status
    assert re.search(reason, result["stop_reason"]), result["stop_reason"]
    if status == "aborted":                      # it ran until the fault, then stopped
        assert result["event"]["kind"] == "driver_fault"
        # T counts from the run's first tick (the drives' clock starts at enable, earlier).
        rows = list(csv.DictReader(open(out_csv, encoding="utf-8")))
        first_s = float(rows[0]["t_s"])
        assert result["event"]["t_s"] - first_s >= 0.5 - 0.008, (result["event"]["t_s"], first_s)
        if kind == "can_send_error":            # latched at the refused frame itself
            assert result["event"]["t_s"] - first_s <= 0.5 + 0.1, (result["event"], first_s)


def test_a_drive_fault_kind_on_the_twin_is_a_usage_error_naming_it():
    err = _run("--fault", "unhomed", expect_exit=2)
    assert "--fault: got 'unhomed'" in err and "--driver canopen" in err
