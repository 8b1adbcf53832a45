"""Default resistance thresholds (spasm protection), per joint.

The supervisor checks the patient's resistance: the interaction torque the robot measures minus
the weight of the patient's arm (``app.twin.arm.ArmWeight``, from the patient's body mass and
segments). Without that subtraction one threshold could not serve light and heavy arms: a relaxed
arm loads the shoulder with up to 14.5 N·m at 75 kg and 27.4 N·m at 150 kg in the exercise
templates, while what is left after it, the arm's passive tone and inertia, stays under 2.8 N·m
at the shoulder and 1.7 N·m at the elbow at either mass (all templates, both robots, on the twin).

These defaults (our choice) leave room above that for a 20 % error in the anthropometric masses
of a 150 kg patient (about 5.5 N·m at the shoulder, 1.6 N·m at the elbow) and sit well below the
resistance of the twin's default spastic elbow in the elbow lift (about 10 N·m); a prescription
may set its own, up to a per-joint ceiling.

The ceilings (our choice: twice each default) bound what a prescription, the CLI or a Python
caller may set: a threshold is the torque the robot keeps pushing against a resisting joint
before it stops, so one number meant for the shoulder must not become the wrist's threshold.
A value above a joint's ceiling is refused naming the joint, never clamped.
"""

import math
from collections.abc import Mapping, Sequence

from app.exceptions import InvalidInput

DEFAULT_INTERACTION_MAX_NM = {
    "shoulder_abduction": 10.0,
    "shoulder_flexion": 10.0,
    "shoulder_rotation": 6.0,
    "elbow_flexion": 4.0,
    "forearm_rotation": 3.0,
    "wrist_flexion": 3.0,
    "wrist_deviation": 3.0,
}


INTERACTION_CEILING_NM = {joint: 2.0 * nm for joint, nm in DEFAULT_INTERACTION_MAX_NM.items()}


def interaction_limits_nm(joint_names: Sequence[str],
                          given: float | Mapping[str, float] | Sequence[float] | None = None
                          ) -> list[float]:
    """Per-joint thresholds [N·m] for ``joint_names``: ``given`` (one number for every joint, a
    mapping joint id -> N·m over the defaults, or one number per joint) or the defaults.
    Each must be finite, > 0 and at most the joint's ceiling (``INTERACTION_CEILING_NM``), else
    :class:`InvalidInput` naming the joint (``interaction_max_nm.<joint>``)."""
    names = tuple(joint_names)
    if given is None:
        given = {}
    if isinstance(given, Mapping):
        unknown = sorted(set(given) - set(names))
        if unknown:
            raise InvalidInput(f"interaction_max_nm.{unknown[0]}", given[unknown[0]],
                               "a joint of this robot: " + ", ".join(names))
        values = [given.get(j, DEFAULT_INTERACTION_MAX_NM[j]) for j in names]
    elif isinstance(given, (int, float)) and not isinstance(given, bool):
        values = [given] * len(names)
    elif isinstance(given, Sequence) and not isinstance(given, str) and len(given) == len(names):
        values = list(given)
    else:
        raise InvalidInput("interaction_max_nm", given, "a number [N·m], a mapping joint id -> "
                           f"N·m, or {len(names)} numbers")
    for joint, value in zip(names, values):
        ceiling = INTERACTION_CEILING_NM[joint]
        number = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not (number and math.isfinite(value) and 0 < value <= ceiling):
            raise InvalidInput(f"interaction_max_nm.{joint}", value,
                               f"a resistance threshold > 0 and <= {ceiling:g} N·m, the "
                               f"{joint} ceiling (default {DEFAULT_INTERACTION_MAX_NM[joint]:g})")
    return [float(v) for v in values]
