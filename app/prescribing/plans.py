"""Planning a stored patient's exercise, storing the plan exactly, and re-making it."""

from __future__ import annotations

import json

import numpy as np

from app.exceptions import InvalidInput
from app.kinematics import Robot
from app.prescribing.robots import fitted_robot
from app.trajectory import (ExercisePlan, FitChange, PiecewiseQuintic, PlannedKeyframe,
                            RomProfile, exercise_template, plan_exercise, validate)
from app.trajectory.export import trajectory_document

MAX_TRAJECTORY_SAMPLES = 100_000  # our bound on one trajectory document
PLAN_OPTIONS = ("duration_s", "repetitions", "hold_s", "fraction", "fit_fraction",
                "warm_up_cycles", "warm_up_start_deg")


def rom_profile(robot, rom_row: dict) -> RomProfile:
    """A stored ROM version (or a prescription's snapshot) as a profile for ``robot``."""
    return RomProfile.for_robot(robot, rom_row["joints"],
                                max_velocity_deg_s=rom_row["max_velocity_deg_s"],
                                max_acceleration_deg_s2=rom_row["max_acceleration_deg_s2"],
                                humerus_twist_deg=rom_row.get("humerus_twist"))


def rom_document(rom_row: dict) -> dict:
    """A stored ROM version with every joint's range (the device's where none was given)."""
    profile = rom_profile(fitted_robot(rom_row["robot"], {}), rom_row)
    document = profile.to_document()
    joints = {joint: {k: round(v, 9) for k, v in bounds.items()}      # 119.99999999999999 -> 120
              for joint, bounds in document["joints"].items()}
    twist = {k: round(v, 9) for k, v in document["humerus_twist"].items()}
    return {**rom_row, "joints": joints, "given_joints": list(rom_row["joints"]),
            "humerus_twist": twist, "given_humerus_twist": rom_row.get("humerus_twist") is not None}


def plan_record(*, robot_id: str, exercise: str, segments_m: dict[str, float], rom_row: dict,
                options: dict, template=None) -> dict:
    """Plan ``exercise`` within the ROM version ``rom_row``; what a prescription stores.
    ``template``: a patient's custom exercise (app.mocap) planned instead of a shipped one.
    Raises :class:`RomViolation` (joint, time, angle) when the motion leaves the limits."""
    robot = fitted_robot(robot_id, segments_m)
    rom = rom_profile(robot, rom_row)
    asked = {k: v for k, v in options.items() if k in PLAN_OPTIONS and v is not None}
    plan = plan_exercise(robot, exercise if template is None else template, rom=rom, **asked)
    parameters = {**plan.parameters, **{k: asked[k] for k in ("fit_fraction", "warm_up_cycles",
                                                              "warm_up_start_deg") if k in asked}}
    trajectory = plan.trajectory
    source = (template or exercise_template(plan.exercise, robot)).source
    return {"robot": robot.id, "exercise": plan.exercise, "parameters": parameters,
            "rom": rom.to_document(), "segments_m": dict(segments_m), "plan": {
                "duration_s": plan.duration_s, "nominal_duration_s": plan.nominal_duration_s,
                "durations_s": trajectory.durations_s.tolist(),
                "coefficients": trajectory.coefficients.tolist(),
                "keyframes": [{"name": k.name, "cycle": k.cycle, "t_s": k.t_s,
                               "q_rad": k.q.tolist(), "source": k.source}
                              for k in plan.keyframes],
                "adjustments": list(plan.adjustments),
                "fit": [c._asdict() for c in plan.fit],
                "warm_up_margins_deg": list(plan.warm_up_margins_deg),
                "validated_at_hz": plan.validated.rate_hz, "exercise_source": source}}


def plan_from_record(prescription: dict, *, rom_row: dict | None = None,
                     by_extremes: bool = False, robot: Robot | None = None,
                     rom: RomProfile | None = None) -> ExercisePlan:
    """The stored plan re-made exactly and validated again at the control rate: against the
    prescription's ROM snapshot, or against ``rom_row`` (e.g. the patient's current ROM),
    raising :class:`RomViolation` when it no longer fits. ``by_extremes``: validated from the
    segments' exact extremes (the same answer, in milliseconds for a 30-minute plan; see
    :func:`app.trajectory.validate`). ``robot`` and ``rom``: the prescription's fitted robot
    and the ROM profile to validate against, where the caller has them already
    (:func:`app.sessions.preparation.prepare_run`)."""
    if robot is None:
        robot = fitted_robot(prescription["robot"], prescription["segments_m"])
    if rom is None:
        rom = rom_profile(robot, rom_row or prescription["rom"])
    stored = prescription["plan"]
    trajectory = PiecewiseQuintic(np.array(stored["durations_s"]),
                                  np.array(stored["coefficients"]))
    keyframes = tuple(PlannedKeyframe(k["name"], k["cycle"], k["t_s"], np.array(k["q_rad"]),
                                      k["source"]) for k in stored["keyframes"])
    validated = validate(trajectory, robot, rom, rate_hz=stored["validated_at_hz"],
                         by_extremes=by_extremes)
    # A custom exercise (custom-N) has the keyframe templates' parameters.
    template = {"duration_s", "repetitions", "hold_s"} \
        if prescription["exercise"].startswith("custom-") \
        else set(exercise_template(prescription["exercise"], robot).defaults)
    parameters = {k: v for k, v in prescription["parameters"].items() if k in template}
    fit = tuple(FitChange(c["joint"], tuple(c["before_deg"]), tuple(c["after_deg"]), c["scale"])
                for c in stored["fit"])
    return ExercisePlan(prescription["exercise"], robot.id, parameters, validated, keyframes,
                        tuple(stored["adjustments"]), fit, tuple(stored["warm_up_margins_deg"]),
                        stored["nominal_duration_s"])


def trajectory_json(prescription: dict, rate_hz: float) -> bytes:
    """``GET /prescriptions/{id}/trajectory``: the ``rehab plan`` document as JSON bytes."""
    duration = prescription["plan"]["duration_s"]
    if duration * rate_hz + 2 > MAX_TRAJECTORY_SAMPLES:
        raise InvalidInput("rate_hz", rate_hz, f"<= {(MAX_TRAJECTORY_SAMPLES - 2) / duration:.3g}"
                           f" Hz for this {duration:.1f} s prescription (at most "
                           f"{MAX_TRAJECTORY_SAMPLES} samples)")
    document = trajectory_document(plan_from_record(prescription), rate_hz)
    return json.dumps({"prescription_id": prescription["id"], **document}, allow_nan=False,
                      separators=(",", ":")).encode()
