"""Teach by demonstration: a transparent-mode recording becomes a custom exercise, through the
motion-capture issue's keyframe pipeline (:func:`app.mocap.keyframe_extraction.extract_keyframes`
and :func:`~app.mocap.keyframe_extraction.exercise_from_keyframes`), planned within the
patient's ROM like any custom exercise, and stored as one (``source_kind`` "demonstration").

The recording's measured anatomical angles of the motion phase are the capture (decimated to
``rate_hz``); samples up to 2° beyond the ROM (inside the walls' margin) are put on it, as the
importer does with measurement noise.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from app.exceptions import InvalidInput
from app.mocap.keyframe_extraction import (DEFAULT_TOLERANCE_DEG, exercise_from_keyframes,
                                           extract_keyframes)
from app.interaction.motion_samples import motion_samples
from app.trajectory import plan_exercise

if TYPE_CHECKING:                    # types only
    from app.control.recording import Recording
    from app.kinematics import Robot
    from app.motion.samples import SampleBlock
    from app.trajectory import RomProfile

_WALL_MARGIN_DEG = 2.0


class Demonstration(NamedTuple):
    """keyframes (the stored form: name, t_s, stop, posture_deg), the captured series
    ``{"t_s", "anatomical_deg"}``, the template and its plan within the ROM."""

    keyframes: list[dict[str, Any]]      # JSON objects of mixed values
    captured: dict[str, list[Any]]       # t_s (n,) and anatomical_deg (n, dof) as lists
    template: object
    plan: object


def exercise_from_demonstration(recording: Recording | SampleBlock, robot: Robot,
                                rom: RomProfile, *, name: str = "demonstrated",
                                rate_hz: float = 100.0,
                                tolerance_deg: float = DEFAULT_TOLERANCE_DEG) -> Demonstration:
    """The demonstrated motion in ``recording`` (a dry run's recording or a session's stored
    samples; fitted ``robot``, RomProfile ``rom``) as an exercise; refused (InvalidInput)
    without motion samples."""
    t, q = motion_samples(recording)
    return exercise_from_motion(t, q, robot, rom, name=name, rate_hz=rate_hz,
                                tolerance_deg=tolerance_deg)


def exercise_from_motion(t_s: ArrayLike, q: ArrayLike, robot: Robot, rom: RomProfile, *,
                         name: str = "demonstrated",
                         rate_hz: float = 100.0,
                         tolerance_deg: float = DEFAULT_TOLERANCE_DEG) -> Demonstration:
    """:func:`exercise_from_demonstration` from the measured motion itself: ``t_s`` (n,) [s]
    increasing, ``q`` (n, dof) [rad]."""
    t, q = np.asarray(t_s, float), np.asarray(q, float)
    if len(t) < 2:
        raise InvalidInput("recording", int(len(t)), "a demonstration with motion samples")
    if q.shape != (len(t), robot.dof) or not (np.isfinite(t).all() and np.isfinite(q).all()):
        raise InvalidInput("q", list(q.shape), f"({len(t)}, {robot.dof}) finite joint angles")
    if not (np.diff(t) > 0).all():
        raise InvalidInput("t_s", "not increasing", "strictly increasing times")
    step = max(1, round(1.0 / (rate_hz * float(np.median(np.diff(t))))))
    angles = np.degrees(robot.anatomical_from_q(q[::step]))
    t = t[::step] - t[0]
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
