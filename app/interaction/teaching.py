"""Teach by demonstration: a transparent-mode recording becomes a custom exercise, through the
motion-capture issue's keyframe pipeline (:func:`app.mocap.keyframe_extraction.extract_keyframes`
and :func:`~app.mocap.keyframe_extraction.exercise_from_keyframes`), planned within the
patient's ROM like any custom exercise, and stored as one (``source_kind`` "demonstration").

The recording's measured anatomical angles of the motion phase are the capture (decimated to
``rate_hz``); samples up to 2° beyond the ROM (inside the walls' margin) are put on it, as the
importer does with measurement noise.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from app.exceptions import InvalidInput
from app.mocap.keyframe_extraction import (DEFAULT_TOLERANCE_DEG, exercise_from_keyframes,
                                           extract_keyframes)
from app.motion.samples import PHASES
from app.trajectory import plan_exercise

_MOTION = PHASES.index("motion")
_WALL_MARGIN_DEG = 2.0


class Demonstration(NamedTuple):
    """keyframes (the stored form: name, t_s, stop, posture_deg), the captured series
    ``{"t_s", "anatomical_deg"}``, the template and its plan within the ROM."""

    keyframes: list[dict]
    captured: dict
    template: object
    plan: object


def exercise_from_demonstration(recording, robot, rom, *, name: str = "demonstrated",
                                rate_hz: float = 100.0,
                                tolerance_deg: float = DEFAULT_TOLERANCE_DEG) -> Demonstration:
    """The demonstrated motion in ``recording`` (fitted ``robot``, RomProfile ``rom``) as an
    exercise; refused (InvalidInput) without motion samples."""
    moving = recording.phase == _MOTION if recording.n else np.zeros(0, bool)
    if moving.sum() < 2:
        raise InvalidInput("recording", int(moving.sum()), "a demonstration with motion samples")
    t = recording.t_s[moving]
    step = max(1, round(1.0 / (rate_hz * float(np.median(np.diff(t))))))
    t = t[::step] - t[0]
    angles = np.degrees(robot.anatomical_from_q(recording.q[moving][::step]))
    lo, hi = rom.lo_deg, rom.hi_deg
    near = ((angles >= lo - _WALL_MARGIN_DEG) & (angles <= hi + _WALL_MARGIN_DEG))
    angles = np.where(near, np.clip(angles, lo, hi), angles)
    found = extract_keyframes(t, angles, tolerance_deg=tolerance_deg)
    keyframes = [{"name": f"k{i}", "t_s": k.t_s, "stop": k.stop,
                  "posture_deg": dict(zip(robot.joint_names,
                                          (round(a, 4) for a in k.anatomical_deg)))}
                 for i, k in enumerate(found)]
    template = exercise_from_keyframes(name, f"demonstrated: {name}", robot.id, keyframes,
                                       source="demonstrated in transparent mode")
    plan = plan_exercise(robot, template, rom=rom)
    return Demonstration(keyframes, {"t_s": t.tolist(), "anatomical_deg": angles.tolist()},
                         template, plan)
