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
may set its own.
"""

DEFAULT_INTERACTION_MAX_NM = {
    "shoulder_abduction": 10.0,
    "shoulder_flexion": 10.0,
    "shoulder_rotation": 6.0,
    "elbow_flexion": 4.0,
    "forearm_rotation": 3.0,
    "wrist_flexion": 3.0,
    "wrist_deviation": 3.0,
}


def interaction_limits_nm(joint_names, given: float | dict | None = None) -> list[float]:
    """Per-joint thresholds [N·m]: ``given`` (one number, or a per-joint mapping) over the
    defaults."""
    if isinstance(given, (int, float)):
        return [float(given)] * len(joint_names)
    given = given or {}
    return [float(given.get(j, DEFAULT_INTERACTION_MAX_NM[j])) for j in joint_names]
