"""``rehab bench --quick`` runs its fast suites and reports every row with its target (a smoke
run of the benchmark code: the figures are read by people, never asserted on)."""

import json
import math

import pytest

from app.cli import main


def test_the_quick_bench_reports_the_dry_run_paths_with_their_targets(capsys):
    assert main(["bench", "--quick", "--only", "twin", "--only", "trajectory", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    rows = {row["name"]: row for row in report["timings"]}
    for patient in ("relaxed", "spastic"):
        block = rows[f"exo7 fast tick in blocks of 64, {patient}"]
        assert block["target_us"] == 20.0 and isinstance(block["meets_target"], bool)
        assert math.isfinite(block["per_item_us"]) and block["per_item_us"] > 0
        assert f"exo7 fast tick one at a time, {patient}" in rows
    assert all(math.isfinite(row["per_item_us"]) for row in report["timings"])
    assert report["quick"] is True and report["machine"]["cores"] >= 1


def test_the_control_bench_reports_the_stop_latency_and_the_stop_at_each_cap():
    from app.bench import control

    latency = control._stop_latency(runs=1)
    assert latency.target_s == 1e-3 and 0 < latency.per_item_s < 0.5
    for cap in (40.0, 1.0):
        stop = control._stop_at_cap(cap)
        assert stop.target_s == 0.15 and math.isfinite(stop.per_item_s)
        assert f"at the {cap:g}°/s² cap" in stop.name and "(target 1.5°)" in stop.name


def test_the_dry_run_bench_measures_it_against_raw_mj_step_of_the_same_twin_on_both_robots():
    from app.bench import dry_run

    rows = dry_run.run(quick=True)
    assert len(rows) == 6
    for robot_id, (held, replay, dry) in zip(("exo6", "exo7"), (rows[:3], rows[3:])):
        assert all(t.name.startswith(robot_id) for t in (held, replay, dry))
        assert "pose held" in held.name and "set-points" in replay.name
        assert all(math.isfinite(t.per_item_s) and t.per_item_s > 0 for t in (held, replay, dry))
        # the ratios in the row's name, and its target: the set-point step's time over 0.7
        assert f"{held.per_item_s / dry.per_item_s:.2f} of held" in dry.name
        assert dry.target_s == pytest.approx(replay.per_item_s / dry_run.TARGET_RATIO)
        assert isinstance(dry.meets_target, bool)


def test_every_named_suite_is_a_module_with_a_run():
    from app.bench import SUITE_NAMES
    from app.bench.suites import SUITES
    assert tuple(SUITES) == SUITE_NAMES
    assert all(callable(module.run) for module in SUITES.values())


def test_the_interaction_bench_reports_the_tick_cost_and_the_realtime_jitter(capsys):
    assert main(["bench", "--quick", "--only", "interaction", "--json"]) == 0
    rows = {row["name"]: row for row in json.loads(capsys.readouterr().out)["timings"]}
    for mode in ("transparent", "assist"):
        block = rows[f"exo6 {mode} tick in blocks of 1024"]
        assert block["target_us"] == 20.0 and math.isfinite(block["per_item_us"])
        assert rows[f"exo6 {mode} tick one at a time"]["per_item_us"] > 0
    jitter = {name: row for name, row in rows.items()
              if name.startswith("exo6 assist rt jitter p99 (")}
    # at the real-time session's priority (SCHED_FIFO, or said when refused) against 1 ms, and
    # at the ordinary priority for comparison
    assert len(jitter) == 2 and "exo6 assist rt jitter p99 (normal priority)" in jitter
    [fifo] = [row for name, row in jitter.items()
              if name != "exo6 assist rt jitter p99 (normal priority)"]
    assert fifo["target_us"] == 1000.0 and math.isfinite(fifo["per_item_us"])
