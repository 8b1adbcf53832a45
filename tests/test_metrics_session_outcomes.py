"""All metrics of one session in one document, from a synthetic recording: the motion phase
only, the patient's ROM snapshot, safety events, and strict JSON (no NaN)."""

import json

import numpy as np
import pytest

from app.metrics import SessionSignals, session_outcomes

FS = 100.0


def recording(robot, *, approach_s=0.5, motion_s=4.0) -> SessionSignals:
    n_a, n_m = int(approach_s * FS), int(motion_s * FS)
    t = np.arange(n_a + n_m) / FS
    s = np.clip((t - approach_s) / motion_s, 0, 1)
    anatomical = np.zeros((t.size, robot.dof))
    anatomical[:, 3] = 20 + 60 * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)
    anatomical[:n_a, 3] = np.linspace(0, 20, n_a)             # the approach: left out
    q_cmd = robot.q_from_anatomical(np.radians(anatomical))
    lagging = anatomical.copy()
    lagging[:, 3] -= 0.5                                        # a 0.5 deg lag at the elbow
    q = robot.q_from_anatomical(np.radians(lagging))
    qd = np.gradient(q, 1 / FS, axis=0)
    tau = np.zeros_like(q)
    tau[:, 3] = 0.7
    phase = np.array(["approach"] * n_a + ["motion"] * n_m)
    return SessionSignals(t_s=t, phase=phase, q=q, q_cmd=q_cmd, qd=qd, qd_cmd=qd,
                          tau_motor=tau, tau_interaction=tau)


def test_the_document_has_every_metric_of_the_motion_phase(exo6):
    events = [{"t_s": 1.0, "kind": "interaction", "joint": "elbow_flexion", "value": 9.0,
               "limit_value": 8.0, "message": "over"}]
    doc = session_outcomes(recording(exo6), exo6, events=events,
                           rom_joints={"elbow_flexion": {"min_deg": 0, "max_deg": 100}})
    json.dumps(doc, allow_nan=False)                            # strict JSON
    elbow = doc["rom"]["elbow_flexion"]
    assert elbow["commanded_deg"] == pytest.approx([20.0, 80.0])
    assert elbow["achieved_deg"] == pytest.approx([19.5, 79.5])
    assert elbow["of_commanded_pct"] == pytest.approx(100.0)
    assert elbow["of_rom_pct"] == pytest.approx(60.0)
    assert doc["rom"]["shoulder_abduction"]["patient_rom_deg"] == [None, None]
    assert doc["tracking"]["by_joint"]["elbow_flexion"]["max_deg"] == pytest.approx(0.5)
    assert doc["motion_samples"] == 400 and doc["samples"] == 450
    hand = doc["hand"]
    assert hand["movements"] == 1 and hand["velocity_peaks"] == 1
    assert -1.6 < hand["sparc"] < -1.3 and hand["ldlj"] < 0
    assert doc["interaction"]["elbow_flexion"]["peak_nm"] == pytest.approx(0.7)
    assert set(doc["work"]) == {"robot_work_j", "robot_positive_work_j",
                                "interaction_torque_rms_nm"}
    assert doc["work"]["robot_positive_work_j"] >= max(doc["work"]["robot_work_j"], 0.0)
    assert doc["safety_events"] == {"count": 1, "by_kind": {"interaction": 1},
                                    "events": events}


def test_an_empty_recording_gives_an_empty_but_valid_document(exo6):
    empty = SessionSignals.from_samples([], dof=exo6.dof)
    doc = session_outcomes(empty, exo6, rom_joints={}, events=[])
    json.dumps(doc, allow_nan=False)
    assert doc["samples"] == 0 and doc["hand"]["movements"] == 0
    assert doc["tracking"]["rms_deg"] is None
    assert doc["work"]["robot_work_j"] is None


def test_session_outcomes_carry_the_robots_work_on_the_arm():
    import numpy as np
    from app.metrics.work import robot_work
    qd = np.array([[0.1, 0.0], [0.1, 0.0], [-0.1, 0.0]])
    tau = np.array([[2.0, 1.0], [2.0, 1.0], [2.0, np.nan]])
    work = robot_work(qd, tau, 0.01)
    assert work["robot_work_j"] == pytest.approx(0.002)          # 0.2 W, 0.2 W, -0.2 W
    assert work["robot_positive_work_j"] == pytest.approx(0.004)
    assert work["interaction_torque_rms_nm"] == pytest.approx(np.sqrt((4 * 3 + 1 * 2) / 5))
