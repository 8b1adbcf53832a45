"""One Observation per measurement of a finished session, from its stored outcome metrics.

Per moved joint (commanded through >= 0.5 deg): the range moved (``valueRange`` in UCUM deg,
code SNOMED 364564000, the joint as bodySite with the patient's laterality), with components
for the percent of the commanded range and of the patient's ROM. Per session: tracking error
RMS and max (components per joint), SPARC, LDLJ, speed peaks, path length ratio, movement time,
peak and mean hand speed, the peak interaction torque (components per joint), the robot's work
and the interaction torque RMS. Every one has a SNOMED CT body site with the patient's
laterality: the joint, the hand (the hand-path metrics) or the upper limb (the rest). Ids are
``{session}-{metric}`` and ``{session}-rom-{joint}`` (underscores become hyphens).
"""

from __future__ import annotations

from app.fhir import codes
from app.fhir.resources import device_id, ref, session_updated

MOVED_DEG = 0.5
_HAND = (("sparc", "sparc"), ("ldlj", "ldlj"), ("velocity-peaks", "velocity_peaks"),
         ("path-length-ratio", "path_length_ratio"), ("movement-time", "movement_time_s"),
         ("peak-speed", "peak_speed_m_s"), ("mean-speed", "mean_speed_m_s"))


def motion_kind(prescription: dict) -> str:
    """``passive`` when the robot moved the arm (the prescription's interaction mode passive, the
    default), else ``active`` (transparent, assist, resist: the patient moves)."""
    mode = (prescription.get("interaction") or {}).get("mode", "passive")
    return "passive" if mode == "passive" else "active"


def _category(kind: str) -> list[dict]:
    return [{"coding": [codes.CATEGORIES[kind]]}]


def observation_id(sid: int, code: str, joint: str | None = None) -> str:
    return f"{sid}-{code}" + (f"-{joint.replace('_', '-')}" if joint else "")


def _moved(metrics: dict) -> list[str]:
    out = []
    for joint in metrics["joints"]:
        lo, hi = metrics["rom"][joint]["commanded_deg"]
        if lo is not None and metrics["rom"][joint]["achieved_deg"][0] is not None \
                and hi - lo >= MOVED_DEG:
            out.append(joint)
    return out


def session_observations(record, metrics: dict, *, performer: dict) -> list[dict]:
    """The Observations of a finished session with motion (none for a session without)."""
    s = record.session
    if not record.finished or metrics["motion_samples"] < 2:
        return []
    common = {"status": "final",
              "meta": {"lastUpdated": session_updated(s)},
              "method": {"coding": [codes.METHODS[motion_kind(record.prescription)]]},
              "subject": ref("Patient", s["patient_id"]), "partOf": [ref("Procedure", s["id"])],
              "effectivePeriod": {"start": s.get("started_at") or s["created_at"],
                                  "end": s.get("ended_at") or s["created_at"]},
              "issued": s.get("ended_at") or s["created_at"],
              "performer": [performer],
              "device": ref("Device", device_id(record.prescription["robot"], s["driver"]))}
    side = record.patient["side"]
    out = [_rom(s["id"], joint, metrics["rom"][joint], side, common) for joint in _moved(metrics)]
    hand = {**common, "bodySite": codes.body_site(codes.HAND, side, text=f"{side} hand")}
    arm = {**common, "bodySite": codes.body_site(codes.UPPER_LIMB, side,
                                                 text=f"{side} upper limb")}
    tracking = metrics["tracking"]
    for code, key in (("tracking-error-rms", "rms_deg"), ("tracking-error-max", "max_deg")):
        out.append(_metric(s["id"], code, tracking[key], arm, components=[
            (joint, values[key]) for joint, values in tracking["by_joint"].items()]))
    for code, key in _HAND:
        out.append(_metric(s["id"], code, metrics["hand"][key], hand))
    out.append(_metric(s["id"], "interaction-torque-peak",
                       max((v["peak_nm"] for v in metrics["interaction"].values()
                            if v["peak_nm"] is not None), default=None), arm,
                       components=[(j, v["peak_nm"]) for j, v in metrics["interaction"].items()]))
    work = metrics.get("work") or {}
    out.append(_metric(s["id"], "robot-work", work.get("robot_work_j"), arm))
    out.append(_metric(s["id"], "interaction-torque-rms", work.get("interaction_torque_rms_nm"),
                       arm))
    return out


def _value(code: str, value) -> dict:
    if value is None:
        return {"dataAbsentReason": {"coding": [{
            "system": "http://terminology.hl7.org/CodeSystem/data-absent-reason",
            "code": "not-applicable", "display": "Not Applicable"}]}}
    return {"valueQuantity": codes.quantity(value, code)}


def _metric(sid: int, code: str, value, common: dict, *, components=()) -> dict:
    oid = observation_id(sid, code)
    resource = {"resourceType": "Observation", "id": oid,
                "identifier": [{"system": codes.OBSERVATION_SYSTEM, "value": oid}], **common,
                "category": _category("activity"),
                "code": {"coding": [codes.metric_coding(code)],
                         "text": codes.METRICS[code].display}, **_value(code, value)}
    if components:
        resource["component"] = [{"code": {"coding": [codes.joint_coding(joint)]},
                                  **_value(code, v)} for joint, v in components]
    return resource


def _rom(sid: int, joint: str, rom: dict, side: str, common: dict) -> dict:
    lo, hi = rom["achieved_deg"]
    oid = observation_id(sid, "rom", joint)
    return {"resourceType": "Observation", "id": oid,
            "identifier": [{"system": codes.OBSERVATION_SYSTEM, "value": oid}], **common,
            "category": _category("exam"),
            "code": {"coding": [codes.RANGE_OF_JOINT_MOVEMENT, codes.metric_coding("rom")],
                     "text": f"{joint.replace('_', ' ')}: range moved during the session"},
            "bodySite": codes.body_site(codes.BODY_SITES[joint], side,
                                        text=f"{side} {joint.replace('_', ' ')}",
                                        local=codes.joint_coding(joint)),
            "valueRange": {"low": codes.degrees(lo), "high": codes.degrees(hi)},
            "component": [
                {"code": {"coding": [codes.metric_coding("rom-of-commanded")]},
                 **_value("rom-of-commanded", rom["of_commanded_pct"])},
                {"code": {"coding": [codes.metric_coding("rom-of-patient-rom")]},
                 **_value("rom-of-patient-rom", rom["of_rom_pct"])}]}
