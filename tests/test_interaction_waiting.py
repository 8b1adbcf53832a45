"""The assist reference waits for the patient (issue 18 build 2): progress along the planned path,
not the clock, within the clinician's time limit, after which the robot completes the repetition
with full assistance; every reference set-point is a row of the planned motion."""

from __future__ import annotations

import numpy as np
import pytest

from app.exceptions import InvalidInput
from app.interaction import ModeSettings
from app.interaction.progress import COMPLETION_RAMP_S, RATE_RAMP_S
from app.motion.samples import PHASES
from interaction_runs import InteractiveRig

_MOTION = PHASES.index("motion")
WEAK = {"assist_max": 0.3, "assist_initial": 0.3}


@pytest.fixture(scope="module")
def rig():
    return InteractiveRig()


def _path_index(reference: np.ndarray, planned: np.ndarray) -> np.ndarray:
    """Each reference row's index on the planned path, walking it: a row equals the planned
    row of the one before it or the next planned row, bit for bit (-1 and the walk ends
    where neither)."""
    index, p = np.full(len(reference), -1), 0
    for i, row in enumerate(reference):
        if p + 1 < len(planned) and np.array_equal(row, planned[p + 1]) and i:
            p += 1
        elif not np.array_equal(row, planned[p]):
            break
        index[i] = p
    return index


def test_a_patient_who_cannot_follow_is_waited_for_then_the_robot_completes_the_repetition(rig):
    run = rig.run("elbow_lift", mode="assist", capacity=0.0, repetitions=2,
                  settings={**WEAK, "wait_max_s": 3.0})
    assert run["status"] == "completed", run["stop_reason"]
    plan, motion, _ = rig.prepare("elbow_lift", repetitions=2)
    planned_s = plan.duration_s / 2
    for rep in run["repetitions"]:
        assert rep["waited_s"] == pytest.approx(3.0)
        assert rep["completed_by_robot"]
        assert rep["duration_s"] == pytest.approx(planned_s + 3.0 + COMPLETION_RAMP_S, abs=2e-3)
    rec = run["recording"]
    moving = rec.phase == _MOTION
    # every reference set-point is a planned one, taken in order: the path never runs back
    index = _path_index(rec.q_cmd[moving], motion.q)
    assert (index >= 0).all()
    assert np.diff(index).max() == 1
    assert index[-1] == len(motion.q) - 1
    # its velocity is the planned one at that row scaled by a rate 0..1, at rest while it waits
    qd_cmd, qd_plan = rec.qd_cmd[moving], motion.qd[index]
    rate = np.divide(qd_cmd, qd_plan, out=np.ones_like(qd_cmd), where=qd_plan != 0)
    assert (rate >= 0).all() and (rate <= 1 + 1e-12).all()
    at_rest = (qd_cmd == 0).all(axis=1) & (qd_plan != 0).any(axis=1)
    assert at_rest.sum() >= 2 * (3.0 + COMPLETION_RAMP_S - RATE_RAMP_S) / 1e-3 - 4


def test_a_patient_who_keeps_up_is_never_waited_for(rig):
    run = rig.run("elbow_lift", mode="assist", capacity=0.9, repetitions=2)
    assert run["status"] == "completed", run["stop_reason"]
    plan, _, _ = rig.prepare("elbow_lift", repetitions=2)
    assert [r["waited_s"] for r in run["repetitions"]] == [0.0, 0.0]
    assert sum(r["duration_s"] for r in run["repetitions"]) == pytest.approx(plan.duration_s,
                                                                              abs=2e-3)


def test_a_time_limit_of_zero_is_the_clock(rig):
    run = rig.run("elbow_lift", mode="assist", capacity=0.0, repetitions=2,
                  settings={**WEAK, "wait_max_s": 0.0})
    assert run["status"] == "completed", run["stop_reason"]
    _, motion, _ = rig.prepare("elbow_lift", repetitions=2)
    rec = run["recording"]
    np.testing.assert_array_equal(rec.q_cmd[rec.phase == _MOTION], motion.q)
    assert not any(r["completed_by_robot"] for r in run["repetitions"])


def test_waiting_in_blocks_runs_the_tick_by_tick_run_sample_for_sample():
    runs = [InteractiveRig().run("elbow_flexion", mode="assist", capacity=0.0, duration_s=2.0,
                                 repetitions=2, hold_s=0.1, block_ticks=ticks,
                                 settings={**WEAK, "wait_max_s": 0.7, "wait_band_deg": 2.0})
            for ticks in (1, 1024)]
    tick, block = (r["recording"] for r in runs)
    assert tick.n == block.n > 4000
    for name in ("q", "qd", "q_cmd", "qd_cmd", "tau_motor", "tau_interaction"):
        np.testing.assert_array_equal(getattr(tick, name), getattr(block, name), err_msg=name)
    assert runs[0]["repetitions"] == runs[1]["repetitions"]
    assert all(r["waited_s"] > 0 for r in runs[0]["repetitions"])


@pytest.mark.parametrize("field, value", [("wait_max_s", -1.0), ("wait_max_s", 121.0),
                                          ("wait_band_deg", 0.1), ("wait_band_deg", float("nan"))])
def test_the_time_limit_and_the_band_are_validated(field, value):
    with pytest.raises(InvalidInput) as caught:
        ModeSettings(mode="assist", **{field: value})
    assert field in str(caught.value)


def _line_motion(n=2000, dof=2):
    """Out and back: joint 0 from 0 to 0.5 rad and back at 1 kHz; joint 1 still."""
    from app.control.controller import Motion
    s = np.linspace(0.0, 1.0, n)
    q = np.zeros((n, dof))
    q[:, 0] = 0.5 * np.sin(np.pi * s)
    qd = np.gradient(q, 1e-3, axis=0)
    return Motion(q, qd, np.gradient(qd, 1e-3, axis=0))


def _progress(motion, **options):
    from app.interaction.progress import Progress
    return Progress.for_repetition(motion, 0, len(motion.q), wait_max_s=options.pop("wait", 1.0),
                                   band_deg=5.0, period_s=1e-3, **options)


def _decide(progress, q_measured):
    """One decision from the measured pose, as the schedule makes it."""
    lagging = bool(progress.reads_lag and q_measured is not None
                   and progress.lagging(q_measured))
    return progress.next_step(lagging, 4096)


def test_the_reference_holds_for_a_patient_behind_and_not_for_one_ahead():
    motion = _line_motion()
    behind, ahead = _progress(motion), _progress(motion)
    for progress in (behind, ahead):
        _decide(progress, None)
        while progress.p < 400:
            _decide(progress, motion.q[progress.p])      # on the path: it advances
    p = behind.p
    _decide(behind, motion.q[p] - [0.2, 0.0])             # 11° behind on the way out
    _decide(ahead, motion.q[p] + [0.2, 0.0])              # 11° ahead
    assert behind.waited == 20 and behind.rate < 1.0
    assert ahead.waited == 0 and ahead.rate == 1.0
    # short of the turning point, as the path turns back: still behind, still waited for
    turn = _progress(motion)
    turn.travelled = 1000.0 - 10
    _decide(turn, motion.q[990] - [0.2, 0.0])
    assert turn.waited == 20


def test_the_rate_changes_keep_the_commanded_acceleration_within_the_cap():
    motion = _line_motion()
    cap = np.array([0.2, 0.2])                  # rad/s², tight: the planned peak is 1.2 rad/s²
    cap[0] = 1.1 * np.abs(motion.qdd[:, 0]).max()
    progress = _progress(motion, qdd_max=cap, wait=10.0)
    progress.travelled = 300.0
    far = motion.q[300] - [0.3, 0.0]
    accelerations = []
    for _ in range(40):                         # hold, then go: both ramps of the rate
        measured = far if len(accelerations) < 20 else motion.q[progress.p]
        step = _decide(progress, measured)
        qdd = (step.rate[:, None] ** 2 * motion.qdd[step.index]
               + step.rate_change[:, None] / 1e-3 * motion.qd[step.index])
        accelerations.append(np.abs(qdd).max(axis=0))
    assert (np.max(accelerations, axis=0) <= cap + 1e-9).all()
    assert progress.waited == 400 and progress.rate == 1.0
