"""All of a session's outcome metrics, as one JSON-ready document (angles in anatomical degrees).

``session_outcomes(signals, robot, rom_joints=..., events=...)`` is pure: the same recording,
robot and ROM give the same document, bit for bit. Joint metrics use the 'motion' phase; the
hand metrics use the hand path from FK of the measured q over that phase.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from app.metrics.interactive import interactive_outcomes
from app.metrics.work import robot_work
from app.metrics.hand import hand_positions_m, movements, path_length_ratio
from app.metrics.interaction import resistance
from app.metrics.joints import range_deg, rom_comparison, tracking_error_deg
from app.metrics.signals import SessionSignals

METRICS_VERSION = 3             # bump when a definition changes: stored outcomes are recomputed
# 2: "work", the robot's mechanical work on the arm (app.metrics.work.robot_work)
# 3: "interactive", the mode's figures from the recorded channels (app.metrics.interactive)


def _num(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _pair(column) -> list[float | None]:
    return [_num(column[0]), _num(column[1])]


def _mean(values) -> float | None:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.mean(finite)) if finite else None


def rom_bounds_deg(robot, rom_joints: dict) -> np.ndarray:
    """The patient's ROM (2, dof) [deg] from ``{joint: {min_deg, max_deg}}`` (NaN where absent)."""
    out = np.full((2, robot.dof), np.nan)
    for j, name in enumerate(robot.joint_names):
        bounds = rom_joints.get(name)
        if bounds:
            out[:, j] = bounds["min_deg"], bounds["max_deg"]
    return out


def session_outcomes(signals: SessionSignals, robot, *, rom_joints: dict,
                     events: list[dict]) -> dict:
    """The metrics document of one session (see the README's metric table for definitions)."""
    motion = signals.motion()
    names = list(robot.joint_names)
    fs = motion.rate_hz if motion.n > 1 else signals.rate_hz
    measured = np.degrees(robot.anatomical_from_q(motion.q)) if motion.n else np.zeros((0, robot.dof))
    commanded = np.degrees(robot.anatomical_from_q(motion.q_cmd)) if motion.n else measured
    achieved, prescribed = range_deg(measured), range_deg(commanded)
    rom = rom_bounds_deg(robot, rom_joints)
    comparison = rom_comparison(achieved, prescribed, rom)
    tracking = tracking_error_deg(motion.q, motion.q_cmd)
    hand = _hand(robot, motion, fs)
    res = resistance(motion.q, motion.qd, motion.tau_interaction) if motion.n else None
    return {
        "version": METRICS_VERSION,
        "joints": names,
        "samples": signals.n,
        "motion_samples": motion.n,
        "rate_hz": _num(fs) if motion.n > 1 else None,
        "duration_s": _num(signals.t_s[-1] - signals.t_s[0]) if signals.n > 1 else 0.0,
        "motion_duration_s": _num(motion.t_s[-1] - motion.t_s[0]) if motion.n > 1 else 0.0,
        "rom": {name: {"achieved_deg": _pair(achieved[:, j]),
                       "commanded_deg": _pair(prescribed[:, j]),
                       "patient_rom_deg": _pair(rom[:, j]),
                       "of_commanded_pct": _num(comparison["of_commanded_pct"][j]),
                       "of_rom_pct": _num(comparison["of_rom_pct"][j])}
                for j, name in enumerate(names)},
        "tracking": {"rms_deg": _num(tracking["rms_all_deg"]),
                     "max_deg": _num(tracking["max_all_deg"]),
                     "by_joint": {name: {"rms_deg": _num(tracking["rms_deg"][j]),
                                         "max_deg": _num(tracking["max_deg"][j])}
                                  for j, name in enumerate(names)} if motion.n else {}},
        "hand": hand,
        "interactive": interactive_outcomes(motion, robot, 1.0 / fs if motion.n > 1 else None),
        "work": {key: _num(value) for key, value in robot_work(
            motion.qd, motion.tau_interaction, 1.0 / fs).items()} if motion.n > 1 else
        {"robot_work_j": None, "robot_positive_work_j": None, "interaction_torque_rms_nm": None},
        "interaction": {} if res is None else {
            name: {"peak_nm": _num(res.peak_nm[j]), "rms_nm": _num(res.rms_nm[j]),
                   "stiffness_nm_per_rad": _num(res.stiffness_nm_per_rad[j]),
                   "damping_nm_s_per_rad": _num(res.damping_nm_s_per_rad[j]),
                   "offset_nm": _num(res.offset_nm[j]), "r2": _num(res.r2[j])}
            for j, name in enumerate(names)},
        "safety_events": {"count": len(events),
                          "by_kind": dict(sorted(Counter(e["kind"] for e in events).items())),
                          "events": [{k: e.get(k) for k in ("t_s", "kind", "joint", "value",
                                                             "limit_value", "message")}
                                     for e in events]},
    }


def _hand(robot, motion: SessionSignals, fs: float) -> dict:
    positions = hand_positions_m(robot, motion.q)
    if positions.shape[0] < 4 or not np.isfinite(positions).all():
        return {"movements": 0, "path_length_m": 0.0, "by_movement": [], "sparc": None,
                "ldlj": None, "velocity_peaks": None, "path_length_ratio": None,
                "movement_time_s": None, "peak_speed_m_s": None, "mean_speed_m_s": None}
    found = movements(positions, fs, motion.t_s)
    rows = [{k: (_num(v) if isinstance(v, float) else v) for k, v in m._asdict().items()}
            for m in found]
    return {"movements": len(found),
            "path_length_m": _num(path_length_ratio(positions)[0]),
            "sparc": _mean(r["sparc"] for r in rows),
            "ldlj": _mean(r["ldlj"] for r in rows),
            "velocity_peaks": _mean(r["velocity_peaks"] for r in rows),
            "path_length_ratio": _mean(r["path_length_ratio"] for r in rows),
            "movement_time_s": _mean(r["movement_time_s"] for r in rows),
            "peak_speed_m_s": max((r["peak_speed_m_s"] for r in rows), default=None),
            "mean_speed_m_s": _mean(r["mean_speed_m_s"] for r in rows),
            "by_movement": rows}
