"""Robots fitted to patients, each model read once (models are data, fixed while serving)."""

from __future__ import annotations

from functools import lru_cache

from app.exceptions import InvalidInput
from app.kinematics import Robot, load_robot


@lru_cache(maxsize=16)
def robot_by_id(robot_id: str) -> Robot:
    """The robot with its model's default segments (an unknown id raises UnknownRobot)."""
    return load_robot(robot_id)


def fitted_robot(robot_id: str, segments: dict[str, float]) -> Robot:
    """The robot fitted to a patient's segment lengths [m] (upper_arm, forearm, hand)."""
    robot = robot_by_id(robot_id)
    return robot.with_segments(**segments) if segments else robot


def check_side(robot: Robot, patient: dict) -> None:
    """Refuse a robot built for the other arm than the patient's treated ``side`` (422 naming
    ``side``): a right-arm exoskeleton's limits and mapping are wrong for a left arm."""
    if patient.get("side") != robot.model.side:
        raise InvalidInput("side", patient.get("side"),
                           f"{robot.model.side} ({robot.id} is built for the {robot.model.side} "
                           f"arm; patient {patient.get('id')} is treated on the "
                           f"{patient.get('side')} side)")


def patient_body_mass(patient: dict) -> tuple[float, str]:
    """The body mass [kg] that sizes the twin's arm and the supervisor's arm-weight model, and
    where it comes from: the patient record, else the twin's default (said, never silent)."""
    from app.twin.mjcf import DEFAULT_BODY_MASS_KG
    mass = patient.get("mass_kg")
    if mass is None:
        return DEFAULT_BODY_MASS_KG, (f"default {DEFAULT_BODY_MASS_KG:g} kg: patient "
                                      f"{patient.get('id')} has no body mass on record")
    return float(mass), "patient record"
