"""Who did the work: the robot's and the patient's mechanical work on the arm, from a recording.

Per joint and sample, the robot's power on the arm is tau_interaction · qd and the patient's
tau_patient · qd (the driver's estimate of the patient's own joint torque; the twin knows it).
``robot_work_j`` is the robot's net work (negative when it absorbs, as in resist mode);
``robot_work_fraction`` its share of the positive work done on the arm, the positive parts
summed per joint: W+_robot / (W+_robot + W+_patient) (None when the patient's torque is
unknown or nobody did positive work); ``interaction_torque_rms_nm`` the RMS of the interaction
torque over the motion's samples and joints.
"""

from __future__ import annotations

import numpy as np

from app.motion.samples import PHASES

_MOTION = PHASES.index("motion")


def robot_work(qd: np.ndarray, tau_interaction: np.ndarray, period_s: float) -> dict:
    """The robot's work from samples (n, dof) every ``period_s``: ``robot_work_j`` (net),
    ``robot_positive_work_j`` and ``interaction_torque_rms_nm`` (NaN samples left out)."""
    power = np.nan_to_num(np.asarray(tau_interaction) * np.asarray(qd))
    tau = np.asarray(tau_interaction, float)
    finite = tau[np.isfinite(tau)]
    return {"robot_work_j": float(power.sum() * period_s),
            "robot_positive_work_j": float(np.clip(power, 0.0, None).sum() * period_s),
            "interaction_torque_rms_nm": float(np.sqrt(np.mean(finite ** 2))) if finite.size
            else None}


def work_summary(recording, period_s: float, joint_names) -> dict:
    """The work figures of the motion phase of ``recording`` (sampled every ``period_s``)."""
    moving = recording.phase == _MOTION if recording.n else np.zeros(0, bool)
    if not moving.any():
        return {"robot_work_j": 0.0, "robot_positive_work_j": 0.0, "patient_work_j": None,
                "patient_positive_work_j": None, "robot_work_fraction": None,
                "interaction_torque_rms_nm": 0.0, "interaction_torque_rms_by_joint_nm": {}}
    qd = recording.qd[moving]
    tau = recording.tau_interaction[moving]
    rms_by_joint = np.sqrt(np.mean(tau ** 2, axis=0))
    return {**shared_work(qd, tau, recording.tau_patient[moving], period_s),
            "interaction_torque_rms_by_joint_nm": dict(zip(joint_names,
                                                           map(float, rms_by_joint)))}


def shared_work(qd: np.ndarray, tau_interaction: np.ndarray, tau_patient: np.ndarray,
                period_s: float) -> dict:
    """:func:`robot_work` and the patient's part, from samples (n, dof) every ``period_s``:
    ``patient_work_j``, ``patient_positive_work_j`` and ``robot_work_fraction`` (None each
    unless the patient's torque is known at every sample)."""
    robot = robot_work(qd, tau_interaction, period_s)
    robot_positive = robot["robot_positive_work_j"]
    patient = np.asarray(tau_patient, float)
    patient_net = patient_positive = fraction = None
    if patient.size and np.isfinite(patient).all():
        patient_power = patient * qd
        patient_net = float(patient_power.sum() * period_s)
        patient_positive = float(np.clip(patient_power, 0.0, None).sum() * period_s)
        total = robot_positive + patient_positive
        fraction = float(robot_positive / total) if total > 0 else None
    return {**robot, "patient_work_j": patient_net,
            "patient_positive_work_j": patient_positive, "robot_work_fraction": fraction}
