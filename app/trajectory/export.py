"""A plan as the public JSON document (CONTRACT.md ``plan``) or as CSV; degrees at this edge."""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from app.exceptions import InvalidInput
from app.trajectory.piecewise import Samples
from app.trajectory.planner import ExercisePlan

MAX_OUTPUT_RATE_HZ = 10_000.0


def trajectory_document(plan: ExercisePlan, rate_hz: float) -> dict[str, Any]:
    """``{"t_s", "q_deg", "qd_deg_s", "qdd_deg_s2", "anatomical_deg", ...}`` at ``rate_hz``,
    with the keyframes, every adjustment made and what the validation saw."""
    samples = _samples(plan, rate_hz)
    robot, validated = plan.validated.robot, plan.validated
    peaks = validated.peaks
    return {
        "robot": plan.robot_id, "exercise": plan.exercise, "joints": list(robot.joint_names),
        "rate_hz": float(rate_hz), "duration_s": plan.duration_s,
        "nominal_duration_s": plan.nominal_duration_s, "parameters": dict(plan.parameters),
        "t_s": samples.t_s.tolist(),
        "q_deg": np.degrees(samples.q).tolist(),
        "qd_deg_s": np.degrees(samples.qd).tolist(),
        "qdd_deg_s2": np.degrees(samples.qdd).tolist(),
        "anatomical_deg": np.degrees(robot.anatomical_from_q(samples.q)).tolist(),
        "humerus_twist_deg": np.degrees(robot.humerus_twist(samples.q)).tolist(),
        "keyframes": [{"name": k.name, "cycle": k.cycle, "t_s": k.t_s,
                       "q_deg": np.degrees(k.q).tolist(),
                       "anatomical_deg": np.degrees(robot.anatomical_from_q(k.q)).tolist(),
                       "source": k.source} for k in plan.keyframes],
        "adjustments": list(plan.adjustments),
        "fit": [{"joint": c.joint, "before_deg": list(c.before_deg),
                 "after_deg": list(c.after_deg), "scale": c.scale} for c in plan.fit],
        "warm_up_margins_deg": list(plan.warm_up_margins_deg),
        "rom": validated.rom.to_document(),
        "validation": {"rate_hz": validated.rate_hz, "samples": validated.samples_checked,
                       "anatomical_min_deg": np.degrees(peaks.anatomical_min).tolist(),
                       "anatomical_max_deg": np.degrees(peaks.anatomical_max).tolist(),
                       "peak_velocity_deg_s": np.degrees(peaks.speed).tolist(),
                       "peak_acceleration_deg_s2": np.degrees(peaks.acceleration).tolist(),
                       "humerus_twist_min_deg": float(np.degrees(peaks.twist_min)),
                       "humerus_twist_max_deg": float(np.degrees(peaks.twist_max))},
    }


def trajectory_csv(plan: ExercisePlan, rate_hz: float) -> str:
    """One row per sample: t_s, then q_deg, qd_deg_s, qdd_deg_s2 and anatomical_deg per joint
    (columns ``q_deg.<joint>`` ...)."""
    samples = _samples(plan, rate_hz)
    robot = plan.validated.robot
    blocks = {"q_deg": np.degrees(samples.q), "qd_deg_s": np.degrees(samples.qd),
              "qdd_deg_s2": np.degrees(samples.qdd),
              "anatomical_deg": np.degrees(robot.anatomical_from_q(samples.q))}
    header = ["t_s"] + [f"{name}.{joint}" for name in blocks for joint in robot.joint_names]
    table = np.column_stack([samples.t_s, *blocks.values()])
    out = io.StringIO()
    np.savetxt(out, table, delimiter=",", fmt="%.10g", header=",".join(header), comments="")
    return out.getvalue().rstrip("\n")


def _samples(plan: ExercisePlan, rate_hz: float) -> Samples:
    if isinstance(rate_hz, bool) or not isinstance(rate_hz, (int, float)) \
            or not np.isfinite(rate_hz) or not 0 < rate_hz <= MAX_OUTPUT_RATE_HZ:
        raise InvalidInput("rate_hz", rate_hz, f"> 0 and <= {MAX_OUTPUT_RATE_HZ:g} Hz")
    return plan.sample(float(rate_hz))
