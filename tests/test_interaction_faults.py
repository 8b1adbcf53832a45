"""Fault injection in the interaction modes: ``rehab simulate --mode … --fault …`` wraps the
interaction commands (app.control.fault_injection), and each fault trips the supervisor in
transparent and assist modes as it does in passive mode."""

from __future__ import annotations

import json

import pytest

from app.cli import main

FAULTS = [("frozen_encoder", "frozen_encoder", 0.052), ("stale_data", "stale_data", 0.052),
          ("torque_spike", "interaction_torque", 0.002), ("driver_fault", "driver_fault", 0.002),
          ("heartbeat", "heartbeat", 0.202)]


@pytest.mark.parametrize("mode", ["transparent", "assist"])
@pytest.mark.parametrize("fault, kind, within_s", FAULTS)
def test_each_fault_trips_the_supervisor_in_an_interaction_mode(capsys, mode, fault, kind,
                                                                within_s):
    code = main(["simulate", "elbow_lift", "--robot", "exo6", "--repetitions", "1",
                 "--mode", mode, "--patient-model", "active", "--patient-capacity", "0.8",
                 "--fault", fault, "--fault-at-s", "3.0", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    result = json.loads(out)
    assert result["mode"] == mode
    assert result["status"] == "aborted", result["stop_reason"]
    assert result["event"]["kind"] == kind, result["stop_reason"]
    assert -1e-9 <= result["event"]["t_s"] - 3.0 <= within_s, result["event"]
