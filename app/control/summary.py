"""A run's headline numbers, from its recording at the control rate."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.control.braking import REST_SPEED
from app.control.controller import RunResult
from app.control.recording import PHASES

if TYPE_CHECKING:                    # types only
    from app.kinematics import Robot


def run_summary(result: RunResult, robot: Robot, *,
                torque_limits_nm: ArrayLike | None = None) -> dict[str, Any]:
    """status, stop reason, tracking error (motion phase) [deg], ROM reached [anatomical deg],
    peak speed [deg/s], peak motor / interaction torque [N·m], duration and samples. Read from
    the recording's running statistics (:meth:`Recording.stats`), not its arrays."""
    rec = result.recording
    stats = rec.stats()
    moving = stats.motion_samples
    if rec.n:
        # anatomical = offset + sign q, monotone per joint: its extremes are those of q's
        ends = np.degrees(robot.anatomical_from_q(np.stack((stats.q_min, stats.q_max))))
        rom = {name: [float(ends[:, j].min()), float(ends[:, j].max())]
               for j, name in enumerate(robot.joint_names)}
    tracking_sq = stats.tracking_sq_sum * np.degrees(1.0) ** 2        # [deg²]
    summary = {
        "status": result.status,
        "stop_reason": result.stop_reason,
        "event": None if result.event is None else {
            "kind": result.event.kind, "joint": result.event.joint, "t_s": result.event.t_s,
            "value": result.event.value, "limit_value": result.event.limit,
            "message": result.event.message},
        "samples": int(rec.n),
        "stop_latency_ms": None if result.stop_latency_s is None else
        float(result.stop_latency_s * 1e3),
        "duration_s": stats.t_last_s - stats.t_first_s if rec.n > 1 else 0.0,
        "tracking_rms_deg": float(np.sqrt(tracking_sq.sum() / (moving * robot.dof)))
        if moving else 0.0,
        "tracking_max_deg": float(np.degrees(stats.tracking_max.max())) if moving else 0.0,
        "tracking_rms_by_joint_deg": _by_joint(robot, np.sqrt(tracking_sq / moving)
                                               if moving else None),
        "rom_achieved_deg": rom if rec.n else {},
        "peak_velocity_deg_s": float(np.degrees(stats.speed_max.max())) if rec.n else 0.0,
        "max_torque_nm": float(stats.torque_max.max()) if rec.n else 0.0,
        "max_torque_by_joint_nm": _by_joint(robot, stats.torque_max if rec.n else None),
        "max_interaction_torque_nm": float(stats.interaction_max.max()) if rec.n else 0.0,
        "max_interaction_by_joint_nm": _by_joint(robot, stats.interaction_max
                                                 if rec.n else None),
    }
    summary.update(stop_summary(result))
    if torque_limits_nm is not None and rec.n:
        use = stats.torque_max / np.asarray(torque_limits_nm, float)
        summary["torque_use_by_joint"] = _by_joint(robot, use)
    return summary


def _by_joint(robot: Robot, values: NDArray[np.float64] | None) -> dict[str, float | None]:
    if values is None:
        return {}
    return {name: (None if not math.isfinite(v) else float(v))
            for name, v in zip(robot.joint_names, values)}


def stop_summary(result: RunResult) -> dict[str, Any]:
    """The stop, measured on the recorded samples: ``stop_time_s`` from the tick that saw the
    request (or the trip) to the first sample from which every joint's measured speed stays at
    most REST_SPEED (None: the arm never came to rest, e.g. power removed while moving);
    ``stop_distance_deg``, the largest measured joint travel after that tick; whether it was an
    emergency stop, the fault that removed power while braking, and when power went."""
    rec = result.recording
    stopping = np.zeros(0, int)
    if rec.stats().stop_samples:            # else the recording's arrays are not stacked
        stopping = np.flatnonzero(rec.phase == PHASES.index("stop"))
    out: dict[str, Any] = {"stop_time_s": None, "stop_distance_deg": None, "emergency_stop": result.emergency,
           "power_off_t_s": rec.power_off_t_s,
           "escalation": None if result.escalation is None else {
               "kind": result.escalation.kind, "t_s": result.escalation.t_s,
               "message": result.escalation.message}}
    if not len(stopping):
        return out
    first = int(stopping[0])
    q, t = rec.q[first:stopping[-1] + 1], rec.t_s[first:stopping[-1] + 1]
    out["stop_distance_deg"] = float(np.degrees(np.abs(q - q[0]).max()))
    moving = ~np.all(np.abs(rec.qd[first:stopping[-1] + 1]) <= REST_SPEED, axis=1)
    if not moving[-1]:
        rest = int(np.flatnonzero(moving)[-1]) + 1 if moving.any() else 0
        out["stop_time_s"] = float(t[rest] - t[0])
    return out
