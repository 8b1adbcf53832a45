"""A session's interaction figures from its recorded channels: the mode, who did the work, the
assistance and the active range.

Over the motion phase's samples (at the record rate): ``mode`` (the one the motion ran in;
``passive`` for a position-controlled run), the robot's work on the arm and its share of the
positive work (:func:`app.metrics.work.shared_work`: the share and the patient's work need the
patient's torque, recorded where the driver knows it, the twin's simulated patient; None on the
CANopen drives), ``assistance`` (the mean recorded level over the motion's samples and joints:
the assist-as-needed level in assist, 0 in transparent and resist, 1 in passive),
``assistance_by_repetition`` (the mean level of each stretch of constant assistance, the levels
adapting at repetition boundaries) and ``active_rom_deg`` (per joint, the anatomical range the
arm was measured through while it was not position-controlled: what the patient moved, with the
robot's help in assist; None in a passive run).
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from app.metrics.work import shared_work


def _num(value) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def interactive_outcomes(motion, robot, period_s: float | None) -> dict:
    """The ``interactive`` part of the metrics document; ``motion``: the motion phase's
    :class:`SessionSignals`; ``period_s``: its sample period (None: fewer than two samples)."""
    names = list(robot.joint_names)
    modes = Counter(motion.mode.tolist())
    mode = modes.most_common(1)[0][0] if modes else "passive"
    out: dict = {"mode": mode, "robot_work_j": None, "robot_positive_work_j": None,
                 "patient_work_j": None, "patient_positive_work_j": None,
                 "robot_work_fraction": None, "assistance": None,
                 "assistance_by_repetition": [], "active_rom_deg": None}
    if period_s is None:
        return out
    work = shared_work(motion.qd, motion.tau_interaction, motion.tau_patient, period_s)
    out.update({key: _num(work[key]) for key in ("robot_work_j", "robot_positive_work_j",
                                                 "patient_work_j", "patient_positive_work_j",
                                                 "robot_work_fraction")})
    level = motion.assistance
    out["assistance"] = _num(np.nanmean(level)) if np.isfinite(level).any() else None
    out["assistance_by_repetition"] = _stretches(level)
    free = motion.mode != "passive"
    if free.any():
        angles = np.degrees(robot.anatomical_from_q(motion.q[free]))
        out["active_rom_deg"] = {name: [_num(np.nanmin(angles[:, j])),
                                        _num(np.nanmax(angles[:, j]))]
                                 for j, name in enumerate(names)}
    return out


def _stretches(level: np.ndarray) -> list[float | None]:
    """The mean level (over joints) of each run of samples with the same levels."""
    if not len(level):
        return []
    change = np.flatnonzero(np.any(np.diff(level, axis=0) != 0, axis=1)) + 1
    edges = [0, *change.tolist(), len(level)]
    return [_num(np.nanmean(level[a:b])) for a, b in zip(edges, edges[1:])]
