"""Importing a motion capture: file -> markers -> joint angles -> keyframes -> a planned exercise.

The one service the CLI (``rehab mocap import``), the REST upload and the benchmark call. Every
step says what it did: the gaps filled, how the shoulder centre was found, the segment lengths
fitted, the frames the robot could not reach within its device limits, and the planner's own
adjustments (fit, time scaling). A capture beyond the ROM is refused naming the joint, the time
and the angle, unless a fit fraction is given: then the keyframes are fitted into that central
part of the range, as ``rehab plan --fit-fraction`` does, and the fit is reported.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.exceptions import InvalidInput, RomViolation
from app.mocap.c3d_file import read_c3d
from app.mocap.cleaning import DEFAULT_CUTOFF_HZ, DEFAULT_MAX_GAP_S, GapReport, fill_gaps, lowpass
from app.mocap.joint_angles import JointAngles, fitted_segments, solve_joint_angles
from app.mocap.keyframe_extraction import (DEFAULT_TOLERANCE_DEG, exercise_from_keyframes,
                                           extract_keyframes)
from app.mocap.marker_map import check_labels, parse_marker_map
from app.mocap.qualisys_tsv import read_qualisys_tsv
from app.mocap.recording import MarkerRecording
from app.mocap.segment_frames import arm_in_thorax
from app.trajectory import ExercisePlan, RomProfile, plan_exercise
from app.trajectory.export import trajectory_document

READERS = {".c3d": read_c3d, ".tsv": read_qualisys_tsv}
PLAN_RATE_HZ = 100.0
# Captured angles this close beyond a limit are measurement noise of a motion at the limit (a
# subject's arm near the plane-of-elevation singularity at 0° abduction reads -1.2° with half
# a millimetre of marker noise):
# they are put on the limit, and counted in the report. Further out is a motion beyond it.
MEASUREMENT_TOLERANCE_DEG = 2.0     # the supervisor's margin on measured angles too


@dataclass(frozen=True, eq=False)
class MotionImport:
    """Everything an import found and made."""

    recording: MarkerRecording
    sha256: str
    marker_map: dict[str, str]
    gaps: list[GapReport]
    gh_method: str
    angles: JointAngles
    anatomical_deg: np.ndarray
    keyframes: list[dict]
    plan: ExercisePlan
    robot: object
    clamped: dict[str, int]

    def exercise_record(self, name: str) -> dict:
        """What a stored custom exercise holds (storage adds id, patient, version)."""
        return {"name": name, "robot": self.robot.id, "source_kind": self.recording.file_format,
                "source_name": self.recording.source, "source_sha256": self.sha256,
                "marker_map": self.marker_map, "segments_m": self.angles.segments_m,
                "captured": {"t_s": self.recording.t_s.tolist(),
                             "anatomical_deg": self.anatomical_deg.tolist(),
                             "fit": [c.describe() for c in self.plan.fit]},
                "keyframes": self.keyframes}

    def document(self, *, plan_rate_hz: float = PLAN_RATE_HZ) -> dict:
        """The ``rehab mocap import --json`` object."""
        robot, angles = self.robot, self.angles
        outside = []
        for j, joint in enumerate(robot.model.joints):
            bad = ~angles.within[:, j] & angles.reached
            if bad.any():
                first = int(np.argmax(bad))
                worst = self.anatomical_deg[bad, j]
                far = float(worst[np.argmax(np.abs(worst - (joint.min_deg + joint.max_deg) / 2))])
                outside.append({"joint": joint.id, "frames": int(bad.sum()),
                                "first_t_s": float(self.recording.t_s[first]),
                                "furthest_deg": far,
                                "allowed": f"{joint.min_deg:g}..{joint.max_deg:g} deg"})
        missed = np.nonzero(~angles.reached)[0]
        return {
            "source": {"file": self.recording.source, "format": self.recording.file_format,
                       "sha256": self.sha256, "rate_hz": self.recording.rate_hz,
                       "frames": self.recording.frames},
            "robot": robot.id, "joints": list(robot.joint_names),
            "marker_map": self.marker_map,
            "gaps": [{"label": g.label, "gaps": g.gaps, "frames_filled": g.frames_filled,
                      "longest_s": g.longest_s} for g in self.gaps],
            "glenohumeral_centre": self.gh_method,
            "segments_m": {k: round(v, 5) for k, v in angles.segments_m.items()},
            "captured": {"t_s": self.recording.t_s.tolist(),
                         "anatomical_deg": np.round(self.anatomical_deg, 4).tolist()},
            "put_on_limit": {"tolerance_deg": MEASUREMENT_TOLERANCE_DEG,
                             "samples": self.clamped},
            "unreachable": {"frames_without_solution": int(missed.size),
                            "first_t_s": float(self.recording.t_s[missed[0]])
                            if missed.size else None,
                            "outside_device_limits": outside},
            "exercise": {"keyframes": self.keyframes,
                         "duration_s": self.plan.parameters["duration_s"],
                         "adjustments": list(self.plan.adjustments)},
            "plan": trajectory_document(self.plan, plan_rate_hz),
        }


def read_recording(path: str | Path) -> MarkerRecording:
    """A C3D or Qualisys TSV file by its extension."""
    path = Path(path)
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise InvalidInput("file", path.name, "a .c3d or a Qualisys .tsv file")
    if not path.is_file():
        raise InvalidInput("file", str(path), "an existing file")
    return reader(path)


def import_motion(path: str | Path, robot, marker_map, *, rom: RomProfile | None = None,
                  fit_fraction: float | None = None, max_gap_s: float = DEFAULT_MAX_GAP_S,
                  cutoff_hz: float = DEFAULT_CUTOFF_HZ,
                  tolerance_deg: float = DEFAULT_TOLERANCE_DEG,
                  exercise_id: str = "captured",
                  clamp_deg: float = MEASUREMENT_TOLERANCE_DEG,
                  source_name: str | None = None) -> MotionImport:
    """Import the capture in ``path`` for ``robot`` (the model with its default segments: the
    capture's own are fitted) within ``rom`` (default: the device limits). ``source_name``: the
    file's name as the user gave it (an upload is read from a temporary file)."""
    path = Path(path)
    recording = read_recording(path)
    if source_name is not None:
        recording = dataclasses.replace(recording, source=source_name)
    sha256 = hashlib.sha256(path.read_bytes()).hexdigest()
    roles = parse_marker_map(marker_map)
    check_labels(roles, recording.labels)
    paths, gaps = fill_gaps(recording, list(roles.values()), max_gap_s=max_gap_s)
    order = list(roles)
    filtered = lowpass(np.stack([paths[roles[r]] for r in order], axis=1), recording.rate_hz,
                       cutoff_hz)
    arm = arm_in_thorax({r: filtered[:, i] for i, r in enumerate(order)})
    segments = fitted_segments(arm, robot.model.segments_m["hand"])
    fitted = robot.with_segments(**segments)
    angles = solve_joint_angles(fitted, arm)
    anatomical = np.degrees(fitted.anatomical_from_q(angles.q))
    rom = RomProfile.for_robot(fitted) if rom is None else rom
    anatomical, clamped = _clamp_measurement_noise(rom, anatomical, clamp_deg)
    if fit_fraction is None:
        _refuse_beyond(fitted, rom, recording.t_s, anatomical, angles.reached)
    captured = extract_keyframes(recording.t_s, anatomical, tolerance_deg=tolerance_deg)
    keyframes = [{"name": f"k{i}", "t_s": k.t_s, "stop": k.stop,
                  "posture_deg": dict(zip(fitted.joint_names,
                                          (round(a, 4) for a in k.anatomical_deg)))}
                 for i, k in enumerate(captured)]
    template = exercise_from_keyframes(exercise_id, f"captured: {recording.source}", fitted.id,
                                       keyframes,
                                       source=f"motion capture {recording.source} "
                                              f"(sha256 {sha256[:12]})")
    plan = plan_exercise(fitted, template, rom=rom, fit_fraction=fit_fraction)
    if plan.fit:
        keyframes = _fitted_keyframes(fitted, keyframes, plan)
    return MotionImport(recording, sha256, roles, gaps, arm.gh_method, angles, anatomical,
                        keyframes, plan, fitted, clamped)


def _fitted_keyframes(robot, keyframes: list[dict], plan: ExercisePlan) -> list[dict]:
    """The keyframes as the fit moved them (what is stored, so the saved exercise is the
    fitted one); a closing keyframe the template dropped takes the first's posture."""
    first_cycle = {k.name: k for k in plan.keyframes if k.cycle == 0}
    out = []
    for key in keyframes:
        planned = first_cycle.get(key["name"], first_cycle[keyframes[0]["name"]])
        degrees = np.degrees(robot.anatomical_from_q(planned.q))
        out.append({**key, "posture_deg": dict(zip(robot.joint_names,
                                                   (round(float(a), 4) for a in degrees)))})
    return out


def _clamp_measurement_noise(rom: RomProfile, anatomical_deg: np.ndarray, clamp_deg: float
                             ) -> tuple[np.ndarray, dict[str, int]]:
    """Samples within ``clamp_deg`` beyond the ROM put on it; {joint: samples moved}."""
    lo, hi = rom.lo_deg, rom.hi_deg
    near = ((anatomical_deg < lo) & (anatomical_deg >= lo - clamp_deg)) | \
        ((anatomical_deg > hi) & (anatomical_deg <= hi + clamp_deg))
    out = np.where(near, np.clip(anatomical_deg, lo, hi), anatomical_deg)
    return out, {rom.joint_names[j]: int(c)
                 for j, c in enumerate(near.sum(axis=0)) if c}


def _refuse_beyond(robot, rom: RomProfile, t_s, anatomical_deg, reached) -> None:
    """The first captured sample outside the ROM (within the device limits), by time."""
    lo, hi = rom.lo_deg, rom.hi_deg
    outside = ((anatomical_deg < lo - 1e-6) | (anatomical_deg > hi + 1e-6)
               | ~np.isfinite(anatomical_deg)) & reached[:, None]
    if not outside.any():
        return
    frame = int(np.argmax(outside.any(axis=1)))
    j = int(np.argmax(outside[frame]))
    refusal = RomViolation(robot.joint_names[j], float(anatomical_deg[frame, j]), float(lo[j]),
                           float(hi[j]), t_s=float(t_s[frame]))
    refusal.append_reason("the captured motion leaves the ROM; a fit fraction (--fit-fraction F, "
                          "REST fit_fraction) fits its keyframes into the range, reported")
    raise refusal
