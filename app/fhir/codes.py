"""The code systems, codes and units the FHIR facade uses, and why.

Range of motion: the Observations carry SNOMED CT 364564000 "Range of joint movement
(observable entity)", the joint as ``bodySite`` and the patient's side twice: the
``observation-structureLaterality`` extension (SNOMED 24028007 Right, 7771000 Left) and a second
bodySite coding, the post-coordinated SNOMED expression ``<joint>:272741003=<side>`` (272741003
"Laterality (attribute)"), for receivers that read codings only. No LOINC code is used: the
candidates (41355-9 and 41299-9 are *active* ROM, 41316-1 is the end-range *passive* internal
rotation of the right shoulder) describe a goniometric assessment of the joint's range, while a
robot session records the range the arm was moved through inside the prescribed limits.

Body structures (SNOMED CT International, body structure hierarchy): 16982005 "Shoulder region
structure" (the three shoulder motions), 16953009 "Elbow joint structure", 14975008 "Forearm
structure" (pronation/supination happens at the proximal and distal radio-ulnar joints
together; no single radio-ulnar joint concept was checked, so the forearm is named), 74670003
"Wrist joint structure" (flexion and deviation). Several motions share one joint, so the
motion stays in a third bodySite coding, the console's joint id in its local joint CodeSystem.
The session-wide Observations have a body site with laterality too: 85562004 "Hand structure"
for the hand-path metrics (SPARC, LDLJ, speed peaks, path ratio, movement time, hand speeds),
53120007 "Upper limb structure" for those over the arm's joints (tracking error, interaction
torque, the robot's work).

Method (``Observation.method``): local codes ``robot-measured-passive`` (the robot moved the
arm: passive exercise) and ``robot-measured-active`` (the patient moved with the robot
transparent, assisting or resisting); no standard code for a robot-measured range was found.
Category: ``exam`` for ranges of motion, ``activity`` for the movement-quality metrics
(observation-category CodeSystem). Metrics that have no standard code (SPARC, LDLJ, tracking
error, speed peaks, path length ratio, movement time, hand speeds, interaction torque) use the
local metric CodeSystem ``METRIC_SYSTEM``; units are UCUM throughout (``deg``, ``s``, ``m/s``,
``N.m``, ``%``, ``1``).
"""

from __future__ import annotations

from typing import NamedTuple

SNOMED = "http://snomed.info/sct"
LOINC = "http://loinc.org"
UCUM = "http://unitsofmeasure.org"
LOCAL = "urn:rehab-console"
METRIC_SYSTEM = f"{LOCAL}:metric"           # local CodeSystem: the console's outcome metrics
JOINT_SYSTEM = f"{LOCAL}:joint"             # local CodeSystem: joint ids (CONTRACT.md)
EXERCISE_SYSTEM = f"{LOCAL}:exercise"       # local CodeSystem: exercise ids
DEVICE_SYSTEM = f"{LOCAL}:device"
MRN_SYSTEM = f"{LOCAL}:mrn"
USER_SYSTEM = f"{LOCAL}:user"
SESSION_SYSTEM = f"{LOCAL}:session"
PRESCRIPTION_SYSTEM = f"{LOCAL}:prescription"
REPORT_SYSTEM = f"{LOCAL}:report"
OBSERVATION_SYSTEM = f"{LOCAL}:observation"
OBSERVATION_CATEGORY = "http://terminology.hl7.org/CodeSystem/observation-category"
LATERALITY_EXTENSION = "http://hl7.org/fhir/StructureDefinition/observation-structureLaterality"

RANGE_OF_JOINT_MOVEMENT = {"system": SNOMED, "code": "364564000",
                           "display": "Range of joint movement (observable entity)"}
LATERALITY = {"right": {"system": SNOMED, "code": "24028007", "display": "Right"},
              "left": {"system": SNOMED, "code": "7771000", "display": "Left"}}
LATERALITY_ATTRIBUTE = "272741003"
METHOD_SYSTEM = f"{LOCAL}:method"           # local CodeSystem: how a value was measured
_SHOULDER = {"system": SNOMED, "code": "16982005", "display": "Shoulder region structure"}
_WRIST = {"system": SNOMED, "code": "74670003", "display": "Wrist joint structure"}
BODY_SITES = {"shoulder_abduction": _SHOULDER, "shoulder_flexion": _SHOULDER,
              "shoulder_rotation": _SHOULDER,
              "elbow_flexion": {"system": SNOMED, "code": "16953009",
                                "display": "Elbow joint structure"},
              "forearm_rotation": {"system": SNOMED, "code": "14975008",
                                   "display": "Forearm structure"},
              "wrist_flexion": _WRIST, "wrist_deviation": _WRIST}
HAND = {"system": SNOMED, "code": "85562004", "display": "Hand structure"}
UPPER_LIMB = {"system": SNOMED, "code": "53120007", "display": "Upper limb structure"}
METHODS = {"passive": {"system": METHOD_SYSTEM, "code": "robot-measured-passive",
                       "display": "Measured by the rehabilitation robot, passive motion"},
           "active": {"system": METHOD_SYSTEM, "code": "robot-measured-active",
                      "display": "Measured by the rehabilitation robot, active motion"}}
CATEGORIES = {"exam": {"system": OBSERVATION_CATEGORY, "code": "exam", "display": "Exam"},
              "activity": {"system": OBSERVATION_CATEGORY, "code": "activity",
                           "display": "Activity"}}


def lateral_body_site(site: dict, side: str) -> dict:
    """The body structure ``site`` with its laterality, as a post-coordinated SNOMED coding."""
    lat = LATERALITY[side]
    return {"system": SNOMED, "code": f"{site['code']}:{LATERALITY_ATTRIBUTE}={lat['code']}",
            "display": f"{site['display']}, {lat['display'].lower()}"}


def body_site(site: dict, side: str, *, text: str, local: dict | None = None) -> dict:
    """``Observation.bodySite``: the SNOMED structure, the same with its laterality, then
    ``local`` (the joint id) when given; the side also as the structureLaterality extension."""
    coding = [site, lateral_body_site(site, side)] + ([local] if local else [])
    return {"coding": coding, "text": text, "extension": [{
        "url": LATERALITY_EXTENSION, "valueCodeableConcept": {"coding": [LATERALITY[side]]}}]}


class Metric(NamedTuple):
    """A local metric code: its display text, UCUM unit code and human unit."""

    code: str
    display: str
    unit: str
    unit_display: str


METRICS = {m.code: m for m in (
    Metric("rom", "Range of joint movement during the session (min..max reached)", "deg", "deg"),
    Metric("tracking-error-rms", "Joint tracking error, RMS (commanded - measured)", "deg", "deg"),
    Metric("tracking-error-max", "Joint tracking error, maximum |commanded - measured|", "deg",
           "deg"),
    Metric("sparc", "Hand speed smoothness, SPARC (mean per movement)", "1", "1"),
    Metric("ldlj", "Hand smoothness, log dimensionless jerk (mean per movement)", "1", "1"),
    Metric("velocity-peaks", "Hand speed peaks per movement (mean)", "1", "1"),
    Metric("path-length-ratio", "Hand path length / straight-line distance (mean)", "1", "1"),
    Metric("movement-time", "Movement time (mean per movement)", "s", "s"),
    Metric("peak-speed", "Peak hand speed", "m/s", "m/s"),
    Metric("mean-speed", "Mean hand speed during movements", "m/s", "m/s"),
    Metric("interaction-torque-peak", "Peak |interaction torque| (resistance to motion)", "N.m",
           "N.m"),
    Metric("robot-work", "Robot's net mechanical work on the arm (negative: absorbed)", "J",
           "J"),
    Metric("interaction-torque-rms", "Interaction torque, RMS over the motion and joints",
           "N.m", "N.m"),
    Metric("rom-of-commanded", "Range moved, percent of the commanded range", "%", "%"),
    Metric("rom-of-patient-rom", "Range moved, percent of the patient's ROM", "%", "%"),
    Metric("session-report", "Robot-assisted upper-limb therapy session report", "", ""),
)}


def metric_coding(code: str) -> dict:
    return {"system": METRIC_SYSTEM, "code": code, "display": METRICS[code].display}


def joint_coding(joint: str) -> dict:
    return {"system": JOINT_SYSTEM, "code": joint, "display": joint.replace("_", " ")}


def quantity(value: float, code: str) -> dict:
    """A UCUM Quantity of ``value`` in the metric ``code``'s unit."""
    metric = METRICS[code]
    return {"value": value, "unit": metric.unit_display, "system": UCUM, "code": metric.unit}


def degrees(value: float) -> dict:
    return {"value": value, "unit": "deg", "system": UCUM, "code": "deg"}
